"""What this blockc is: its version, and the hash of its own code (part of every cache key, so
an edited or upgraded blockc never reuses what an older one compiled)."""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["__version__", "build_id"]

__version__ = "0.1.0"

_BUILD: str | None = None


def build_id() -> str:
    """Hash of blockc's own code (every .py file and the grammar): part of every cache key, so an
    edited or upgraded blockc never reuses what an older one compiled (numba compiles the
    runtime helpers into each cached kernel)."""
    global _BUILD
    if _BUILD is None:
        root = Path(__file__).resolve().parent  # the package
        h = hashlib.sha256()
        for path in sorted([*root.rglob("*.py"), *root.rglob("*.lark")]):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        _BUILD = h.hexdigest()[:16]
    return _BUILD
