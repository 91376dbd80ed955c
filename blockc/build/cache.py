"""Compiled programs cached by content hash, so that a second process starts warm.

numba cannot cache a function exec'd from a string, so the generated module is written to a file
named by the hash of its text and imported from there; numba then keeps its machine code beside
it (`__pycache__`). A file is never rewritten in place: same name, same text.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
import tempfile
import threading
from pathlib import Path
from types import ModuleType

__all__ = ["cache_dir", "content_hash", "import_generated", "is_compiled", "last_compile_time",
           "load_generated", "module_path", "record_compile_time", "write_generated"]


def cache_dir() -> Path:
    """$BLOCKC_CACHE_DIR, else $XDG_CACHE_HOME/blockc, else ~/.cache/blockc."""
    env = os.environ.get("BLOCKC_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "blockc"


def content_hash(source: str) -> str:
    """What names a generated module: the same diagram, options and blockc give the same."""
    return hashlib.sha256(source.encode("utf-8")).hexdigest()[:24]


def module_path(source: str) -> Path:
    return cache_dir() / f"blockc_{content_hash(source)}.py"


def write_generated(source: str) -> Path:
    """The file of a generated module, written unless it is there."""
    path = module_path(source)
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".py")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(source)
        os.replace(tmp, path)  # atomic: a concurrent process sees the old or the whole file
    return path


def load_generated(source: str) -> tuple[ModuleType, Path]:
    """The generated module of `source`, imported (numba compiles it or loads its cache)."""
    path = module_path(source)
    if path.stem in sys.modules:
        return sys.modules[path.stem], path
    return import_generated(write_generated(source)), path


# One import at a time: numba compiles under its own global lock anyway, and two threads that
# build the same program (a scenario's runs) must not see a module that is still executing.
_IMPORTING = threading.RLock()


def import_generated(path: Path) -> ModuleType:
    """The module at `path`, imported once (numba compiles it or loads its machine code)."""
    name = path.stem
    with _IMPORTING:
        if name in sys.modules:
            return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:  # (a failed or interrupted compile is tried again next time)
            del sys.modules[name]
            raise
        return module


def is_compiled(path: Path) -> bool:
    """Whether numba's cache holds the generated module's machine code (a start from it takes
    a second, a compile can take a minute): beside the module, or under NUMBA_CACHE_DIR where
    numba puts it when that is set."""
    places = [path.parent / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        from numba.core.caching import _CacheLocator  # (numba's own name for the place)

        places.append(Path(os.environ["NUMBA_CACHE_DIR"])
                      / _CacheLocator.get_suitable_cache_subpath(str(path)))
    return any(any(place.glob(f"{path.stem}.*.nbi")) for place in places)


_TIMES = "compile_times.json"  # the last compile time of each source, for progress messages


def last_compile_time(source_key: str) -> float | None:
    try:
        value = json.loads((cache_dir() / _TIMES).read_text(encoding="utf-8")).get(source_key)
    except (OSError, ValueError, AttributeError):
        return None
    return float(value) if isinstance(value, int | float) else None


def record_compile_time(source_key: str, seconds: float) -> None:
    """Best effort: a cache directory that cannot be written only loses the figure."""
    path = cache_dir() / _TIMES
    try:
        times = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(times, dict):
            times = {}
    except (OSError, ValueError):
        times = {}
    times[source_key] = round(seconds, 1)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".json")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(times, f)
        os.replace(tmp, path)
    except OSError:
        pass
