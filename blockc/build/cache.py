"""Compiled programs cached by content hash, so that a second process starts warm.

numba cannot cache a function exec'd from a string, so the generated module is written to a file
named by the hash of its text and imported from there; numba then keeps its machine code beside
it (`__pycache__`). A file is never rewritten in place: same name, same text.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

__all__ = ["cache_dir", "load_generated", "module_path"]


def cache_dir() -> Path:
    """$BLOCKC_CACHE_DIR, else $XDG_CACHE_HOME/blockc, else ~/.cache/blockc."""
    env = os.environ.get("BLOCKC_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "blockc"


def module_path(source: str) -> Path:
    digest = hashlib.sha256(source.encode("utf-8")).hexdigest()[:24]
    return cache_dir() / f"blockc_{digest}.py"


def load_generated(source: str) -> tuple[ModuleType, Path]:
    path = module_path(source)
    name = path.stem
    if name in sys.modules:
        return sys.modules[name], path
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".py")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(source)
        os.replace(tmp, path)  # atomic: a concurrent process sees the old or the whole file
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module, path
