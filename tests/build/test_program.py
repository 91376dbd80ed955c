"""The compiled program: plain-Python equivalence, the content-hash cache, parameters, faults."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blockc
from tests.conftest import EXAMPLES, ROOT

SCRIPT = """
import json, sys, numpy as np, blockc
p = blockc.compile_file(sys.argv[1])
r = p.run(float(sys.argv[2]))
np.save(sys.argv[3], r.data)
stats = getattr(p.kernel, "stats", None)  # a plain function when NUMBA_DISABLE_JIT=1
print(json.dumps({"hits": sum(stats.cache_hits.values()) if stats else -1,
                  "misses": sum(stats.cache_misses.values()) if stats else -1,
                  "module": str(p.module_path)}))
"""


def _run_process(args: list[str], env_extra: dict[str, str], cache: Path) -> dict:
    env = {**os.environ, "BLOCKC_CACHE_DIR": str(cache), **env_extra}
    out = subprocess.run([sys.executable, "-c", SCRIPT, *args], env=env, capture_output=True,
                         text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("example", ["spring_pi.blk", "dc_motor.blk", "four_cylinders.blk"])
def test_plain_python_run_equals_compiled_run(example: str, tmp_path: Path) -> None:
    """NUMBA_DISABLE_JIT=1 runs the same generated module as Python: same numbers."""
    path = str(EXAMPLES / example)
    jit_log, py_log = tmp_path / "jit.npy", tmp_path / "py.npy"
    _run_process([path, "0.2", str(jit_log)], {}, tmp_path / "c1")
    _run_process([path, "0.2", str(py_log)], {"NUMBA_DISABLE_JIT": "1"}, tmp_path / "c2")
    a, b = np.load(jit_log), np.load(py_log)
    assert a.shape == b.shape and a.shape[0] == 2001
    np.testing.assert_array_equal(a, b)


def test_second_process_loads_the_compiled_kernel_from_the_cache(tmp_path: Path) -> None:
    path = str(EXAMPLES / "first_order_lag.blk")
    cold = _run_process([path, "0.01", str(tmp_path / "a.npy")], {}, tmp_path / "cache")
    warm = _run_process([path, "0.01", str(tmp_path / "b.npy")], {}, tmp_path / "cache")
    assert cold["misses"] == 1 and cold["hits"] == 0
    assert warm["hits"] == 1 and warm["misses"] == 0
    assert cold["module"] == warm["module"]
    np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), np.load(tmp_path / "b.npy"))


def test_cache_key_is_the_content(tmp_path: Path) -> None:
    a = blockc.compile_file(EXAMPLES / "first_order_lag.blk")
    b = blockc.compile_file(EXAMPLES / "first_order_lag.blk", tau=0.2)  # a number: same code
    c = blockc.compile_file(EXAMPLES / "first_order_lag.blk", method="euler")  # other code
    assert a.module_path == b.module_path
    assert c.module_path != a.module_path
    digest = hashlib.sha256(a.source.encode()).hexdigest()[:24]
    assert a.module_path.name == f"blockc_{digest}.py"


@pytest.mark.parametrize("kwargs, message", [
    ({"decimate": 10**20}, "decimate must be a whole number from 1 to 9007199254740992 (2^53), "
                           "got 100000000000000000000"),
    ({"duration": "1e30 s"}, "a run of 1e+30 s in frames of 0.0001 s is 1e+34 frames; a run "
                             "has at most 9007199254740992 (2^53)"),
])
def test_a_run_too_long_to_count_is_refused(spring_pi, kwargs, message) -> None:
    with pytest.raises(blockc.BlockcError, match=re.escape(message)):
        spring_pi.run(**{"duration": 1.0, **kwargs})


def test_a_log_larger_than_the_machine_is_refused_before_it_is_allocated(spring_pi) -> None:
    """1e9 s of 100 us frames, 4 columns: 291 TiB, said before anything is allocated."""
    with pytest.raises(blockc.BlockcError, match=r"the log of this run would need 291 TiB "
                                                 r"\(10000000000001 rows of 4 columns\), more "
                                                 r"than this machine's .*: log fewer signals"):
        spring_pi.run("1e9 s")


def test_parameters_change_without_recompiling(spring_pi) -> None:
    kernel = spring_pi.kernel
    base = spring_pi.run(1.0)
    stiffer = spring_pi.run(1.0, params={"k": 16.0, "kp": "4"})
    assert spring_pi.kernel is kernel
    assert not np.array_equal(base["x"], stiffer["x"])
    again = spring_pi.run(1.0)  # the defaults are untouched
    np.testing.assert_array_equal(base["x"], again["x"])
    direct = blockc.compile_file(EXAMPLES / "spring_pi.blk", k=16.0, kp=4).run(1.0)
    np.testing.assert_array_equal(direct["x"], stiffer["x"])


def test_a_parameter_that_shapes_the_code_recompiles() -> None:
    text = "diagram d\n frame 1 s\n param n = 2\n y = DELAY(TIME(), n = n)\n log y\nend\n"
    p = blockc.compile_string(text, "structural.blk")
    assert "n" in p.ir.structural
    np.testing.assert_allclose(p.run(4.0)["y"], [0, 0, 0, 1, 2])
    np.testing.assert_allclose(p.run(4.0, params={"n": 3})["y"], [0, 0, 0, 0, 1])


def test_parameter_units_are_converted_and_checked() -> None:
    p = blockc.compile_file(EXAMPLES / "first_order_lag.blk")
    assert p.params["tau"] == pytest.approx(0.05)
    r = p.run(0.2, params={"t0": "50 ms"})
    assert r["u"][r.t < 0.0499].max() == 0 and r["u"][r.t > 0.0501].min() == 1
    with pytest.raises(blockc.BlockcError, match="time.*mass|mass.*time"):
        p.run(0.1, params={"tau": "3 kg"})


def test_non_finite_state_stops_the_run_with_the_block_and_time() -> None:
    text = ("diagram blowup\n  frame 10 ms\n  method euler\n"
            "  u = IF(TIME() >= 0.5, 1 / 0, 1)\n  x = INT(u)\n  log x\nend\n")
    p = blockc.compile_string(text, "blowup.blk")
    with pytest.raises(blockc.SimulationError) as info:
        p.run(2.0)
    err = info.value
    assert "INT 'x'" in err.message and "t = 0.51 s" in err.message
    assert (err.span.line, err.span.col) == (5, 7)
    log = err.result
    assert len(log) == 51 and log.t[-1] == pytest.approx(0.5)  # the log up to the fault
    assert np.all(np.isfinite(log["x"]))
    np.testing.assert_allclose(log["x"], np.arange(51) * 0.01, atol=1e-12)


def test_generated_module_shows_each_block_under_its_source_line(spring_pi) -> None:
    src = spring_pi.source
    assert "# e = r - x    [EXPR @ spring_pi:11:3]" in src
    assert "# v = INT((w - c * v - k * x) / m, ic = 0)    [INT @ spring_pi:15:7]" in src
    compile(src, "generated.py", "exec")  # valid Python


def test_ir_dump_is_deterministic_and_golden(spring_pi) -> None:
    golden = (ROOT / "tests" / "golden" / "spring_pi.dump").read_text(encoding="utf-8")
    assert spring_pi.dump() == golden
    assert blockc.compile_file(EXAMPLES / "spring_pi.blk").dump() == golden


def test_result_files(spring_pi, tmp_path: Path) -> None:
    r = spring_pi.run(0.01)
    r.save(tmp_path / "out.csv")
    r.save(tmp_path / "out.npz")
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert lines[0] == "t [s],x,v,u" and len(lines) == 1 + len(r)
    z = np.load(tmp_path / "out.npz")
    np.testing.assert_array_equal(z["t"], r.t)
    np.testing.assert_array_equal(z["u"], r["u"])
    csv_back = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(csv_back, r.data)  # repr() round-trips every float
    with pytest.raises(KeyError, match="not logged"):
        r["nosuch"]


def _copy_of_blockc(tmp_path: Path) -> Path:
    """A copy of blockc's package to edit (its folder goes on PYTHONPATH), without caches."""
    import shutil

    pkg = tmp_path / "pkg"
    shutil.copytree(ROOT / "blockc", pkg / "blockc",
                    ignore=shutil.ignore_patterns("__pycache__"))
    return pkg


def _printed(code: str, env: dict[str, str], cwd: Path) -> str:
    """What `python -c code` prints, in a process of its own."""
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300, cwd=cwd)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_an_edited_blockc_never_reuses_what_an_older_one_compiled(tmp_path: Path) -> None:
    """The cache keys include a hash of blockc's own code (numba compiles the runtime helpers
    into each cached kernel): change a helper, and the same cache gives the new result."""
    pkg = _copy_of_blockc(tmp_path)
    model = tmp_path / "lim.blk"
    model.write_text("diagram lim\n  frame 1 ms\n  y = LIMIT(TIME() * 0 + 10, -5, 5)\n"
                     "  log y\nend\n")
    code = f"import blockc; print(blockc.compile_file({str(model)!r}).run(0.002)['y'][0])"
    env = {**os.environ, "PYTHONPATH": str(pkg), "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}

    def run() -> str:
        return _printed(code, env, tmp_path)

    assert run() == "5.0"
    # the language's arithmetic is defined in ir/ieee.py and compiled by the runtime
    runtime = pkg / "blockc" / "ir" / "ieee.py"
    text = runtime.read_text()
    assert "        return hi\n" in text
    runtime.write_text(text.replace("        return hi\n", "        return hi + 1.0\n"))
    assert run() == "6.0"


def test_a_cached_runtime_function_follows_an_edit_of_what_it_calls(tmp_path: Path) -> None:
    """numba would keep a cached function while its own file is unchanged, though its machine
    code holds what it calls from another file; blockc's functions are stamped with the hash of
    all of blockc's code instead (runtime/_jit.py): edit only the callee's file, and the caller
    gives the new result."""
    pkg = _copy_of_blockc(tmp_path)
    runtime = pkg / "blockc" / "runtime"
    (runtime / "_probe_caller.py").write_text(
        "from ._jit import jit\nfrom ._probe_callee import twice\n\n\n"
        "@jit\ndef caller(x):\n    return twice(x) + 1.0\n")
    callee = runtime / "_probe_callee.py"
    callee.write_text("from ._jit import jit\n\n\n@jit\ndef twice(x):\n    return 2.0 * x\n")
    code = "from blockc.runtime._probe_caller import caller; print(caller(1.0))"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(pkg)

    def run() -> str:
        return _printed(code, env, tmp_path)

    assert run() == "3.0"
    assert any((runtime / "__pycache__").glob("_probe_caller.caller-*.nbi"))  # (it is cached)
    assert run() == "3.0"  # (loaded)
    callee.write_text(callee.read_text().replace("2.0 * x", "3.0 * x"))
    assert run() == "4.0"


def test_a_signal_named_t_is_not_hidden_by_the_time_column(tmp_path: Path) -> None:
    r = blockc.compile_string("diagram d\n frame 1 s\n t = 5 + TIME()\n log t\nend\n",
                              "t.blk").run(2.0)
    np.testing.assert_array_equal(r["t"], [5, 6, 7])
    np.testing.assert_array_equal(r.t, [0, 1, 2])
    r.save(tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text().splitlines()[:2] == ["time [s],t", "0.0,5.0"]
