"""Where drumgen keeps what it caches between runs (settled states, crash reports)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """The cache folder: ``$DRUMGEN_CACHE``, default ``~/.cache/drumgen``."""
    return Path(os.environ.get("DRUMGEN_CACHE", Path.home() / ".cache" / "drumgen"))
