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


@pytest.fixture()
def parts(tmp_path) -> tuple[Path, Path]:
    """The small plant and controller of tests/test_system.py as files: plant.blk, ctl.blk."""
    from .test_system import CONTROLLER, PLANT

    (tmp_path / "plant.blk").write_text(PLANT)
    (tmp_path / "ctl.blk").write_text(CONTROLLER)
    return tmp_path / "plant.blk", tmp_path / "ctl.blk"


def assert_error_at(load, path: Path, where: str, message: str) -> None:
    """`load(path)` fails with one message that starts with `path:line:col: ` and says
    `message`: how each located mistake in a YAML file is checked."""
    import blockc

    with pytest.raises(blockc.BlockcError) as info:
        load(path)
    text = str(info.value)
    assert text.startswith(f"{path}:{where}: "), text
    assert message in text
