"""Shared fixtures. Every test session compiles into its own cache directory, so a test never
depends on what an earlier run left behind (and the warm-start test can count cache hits)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "models" / "examples"

_CACHE = tempfile.mkdtemp(prefix="blockc-test-cache-")
os.environ["BLOCKC_CACHE_DIR"] = _CACHE


@pytest.fixture(scope="session")
def cache_dir() -> Path:
    return Path(_CACHE)


@pytest.fixture(scope="session")
def spring_pi():
    import blockc

    return blockc.compile_file(EXAMPLES / "spring_pi.blk")
