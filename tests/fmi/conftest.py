"""What the FMU tests share: a folder of their own for the FMU instances' extractions."""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest


@pytest.fixture
def fmu_folders(tmp_path, monkeypatch) -> Callable[[], list[Path]]:
    """The instances' extracted folders (fmi/instance.py makes one per instance with
    tempfile.mkdtemp) go into a folder of this test's own: the returned function lists those
    left there, so another test's instances, in another worker at the same time, are not
    counted."""
    own = tmp_path / "extracted"
    own.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(own))
    return lambda: sorted(own.glob("blockc-fmu-*"))
