"""The log is read from the signal image: what is logged is data, not code.

A changed log list loads the same machine code (a second process with another list compiles
nothing), and every kind of signal reaches its column: real and boolean, outside a for loop
and inside one (where the template's signal array is a slice of the image).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blockc

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "models" / "examples"

# closed: a boolean of each looped cylinder; hot: a boolean outside the loop
SOURCE = (EXAMPLES / "four_cylinders.blk").read_text(encoding="utf-8").replace(
    "    log theta,", "    hot = p_max > 5 bar\n    log theta,")

SCRIPT = """
import json, sys, numpy as np, blockc
p = blockc.compile_file(sys.argv[1], log=sys.argv[2].split(","))
r = p.run(0.05)
stats = p.kernel.stats
print(json.dumps({"misses": sum(stats.cache_misses.values()),
                  "hits": sum(stats.cache_hits.values()), "module": p.content_hash,
                  "columns": r.names, "first": r.data[1].tolist()}))
"""


def _process(path: Path, log: str, cache: Path) -> dict:
    env = {**os.environ, "BLOCKC_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(path), log], env=env,
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_changed_log_list_compiles_nothing(tmp_path: Path) -> None:
    path = tmp_path / "cyl.blk"
    path.write_text(SOURCE, encoding="utf-8")
    first = _process(path, "theta,p_max", tmp_path / "cache")
    second = _process(path, "cyl[3].closed,hot,cyl[1].v,work_rate", tmp_path / "cache")
    assert first["misses"] == 1
    assert second["misses"] == 0 and second["hits"] == 1
    assert second["module"] == first["module"]
    assert second["columns"] == ["cyl[3].closed", "hot", "cyl[1].v", "work_rate"]


def test_every_kind_of_signal_reaches_its_column() -> None:
    text = (SOURCE, "cyl_image")
    everything = ["theta", "p_max", "hot", "work_rate"] + [
        f"cyl[{j}].{s}" for j in range(4) for s in ("p", "v", "closed", "p_atdc")]
    full = blockc.compile_string(*text, log=everything).run(0.1)
    theta = full["theta"]
    # the booleans against their definition, from the logged reals
    for j in range(4):
        ang = np.mod(theta - math.radians(180 * j), 4 * math.pi)
        closed = (ang < math.pi) | (ang > 3 * math.pi)
        np.testing.assert_array_equal(full[f"cyl[{j}].closed"], closed.astype(float))
        assert 0 < closed.sum() < len(closed)  # both values occur
    hot = full["p_max"] > 5e5
    np.testing.assert_array_equal(full["hot"], hot.astype(float))
    assert 0 < hot.sum() < len(hot)
    np.testing.assert_array_equal(full["p_max"], np.max(
        [full[f"cyl[{j}].p"] for j in range(4)], axis=0))
    # any subset, in any order, is the same numbers as the full list's columns
    subset = ["cyl[2].closed", "work_rate", "cyl[0].p_atdc", "hot", "cyl[3].v"]
    part = blockc.compile_string(*text, log=subset).run(0.1)
    assert part.names == subset
    for name in subset:
        np.testing.assert_array_equal(part[name], full[name])


def test_an_unknown_log_signal_is_refused_when_the_front_end_comes_from_its_cache(
        tmp_path: Path, monkeypatch) -> None:
    """The front end's cache does not depend on the log list, so the request is checked after
    a hit too."""
    monkeypatch.setenv("BLOCKC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("BLOCKC_NO_FRONT_CACHE", raising=False)
    path = tmp_path / "cyl.blk"
    path.write_text(SOURCE, encoding="utf-8")
    blockc.compile_file(path, log=["theta"])
    assert list((tmp_path / "cache").glob("front_*.pkl"))  # the next compile is a hit
    with pytest.raises(blockc.BlockcError, match=r"unknown signal 'cyl\[1\]\.vv'.*"
                                                 r"did you mean 'cyl\[1\]\.v'"):
        blockc.compile_file(path, log=["cyl[1].vv"])
