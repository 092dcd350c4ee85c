"""The package version (one place; ``drumgen.core.version.__version__`` reads it)."""

__version__ = "0.1.0"
