"""The package version (a bottom-layer module: it imports nothing)."""

__version__ = "0.1.0"
