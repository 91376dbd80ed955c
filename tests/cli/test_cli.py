"""The command line, run as a user runs it: a separate process, files in and out."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import blockc
from tests.conftest import EXAMPLES, ROOT


def blockc_cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blockc", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd, env={**os.environ})


def test_version() -> None:
    out = blockc_cli("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"blockc {blockc.__version__}"


def test_check_ok() -> None:
    out = blockc_cli("check", str(EXAMPLES / "spring_pi.blk"))
    assert out.returncode == 0, out.stderr
    assert "ok" in out.stdout and "7 blocks" in out.stdout


def test_run_writes_csv_with_overrides_and_log_choice(tmp_path: Path) -> None:
    out_file = tmp_path / "run.csv"
    out = blockc_cli("run", str(EXAMPLES / "spring_pi.blk"), "--duration", "0.5s",
                     "--frame", "1ms", "--set", "k=8", "--set", "m=2 kg", "--log", "x,e",
                     "--out", str(out_file))
    assert out.returncode == 0, out.stderr
    assert "501 frames" in out.stdout and "us/frame" in out.stdout
    header = out_file.read_text().splitlines()[0]
    assert header == "t [s],x,e"
    data = np.loadtxt(out_file, delimiter=",", skiprows=1)
    api = blockc.compile_file(EXAMPLES / "spring_pi.blk", k=8, m=2, log=["x", "e"]).run(
        0.5, frame=1e-3)
    np.testing.assert_array_equal(data, api.data)


def test_a_closed_pipe_ends_the_output_quietly_and_the_file_is_written(tmp_path: Path) -> None:
    """`blockc run ... | head -1`: the reader leaves after one line; no traceback, no error."""
    out_file = tmp_path / "run.npz"
    proc = subprocess.Popen([sys.executable, "-m", "blockc", "run", str(EXAMPLES / "spring_pi.blk"),
                             "--duration", "0.1s", "--log", "x", "--out", str(out_file)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # nobody reads the output
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, err
    assert "Traceback" not in err and "error" not in err, err  # (a cold start says it compiles)
    assert np.load(out_file)["x"].shape == (1001,)  # the log was written before any output


def test_run_writes_npz_with_decimation(tmp_path: Path) -> None:
    out_file = tmp_path / "run.npz"
    out = blockc_cli("run", str(EXAMPLES / "first_order_lag.blk"), "--duration", "1s",
                     "--decimate", "10", "--method", "euler", "--out", str(out_file), "--quiet")
    assert out.returncode == 0, out.stderr
    assert out.stdout == ""
    z = np.load(out_file)
    assert sorted(z.files) == ["meta:log", "t", "u", "y"]
    np.testing.assert_allclose(z["t"], np.arange(0, 1.0001, 0.01), atol=1e-12)


def test_imports_resolve_relative_to_the_importing_file(tmp_path: Path) -> None:
    out = blockc_cli("run", str(EXAMPLES / "dc_motor.blk"), "--duration", "0.1s", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "loop.ctl.i" in out.stdout


def test_codegen_prints_the_module_with_source_comments() -> None:
    out = blockc_cli("codegen", str(EXAMPLES / "spring_pi.blk"))
    assert out.returncode == 0, out.stderr
    # the sim backend's kernel: no argument or call of the hardware backend's
    signature = ("def run(P, TD, TI, h, k0, n_frames, decim, LOG, LI, SIG, IN, OUT, CHK, Xf8, "
                 "Xi8, Xu8, Xb1, FMA, FMV, FMR, DQ, DR, STOP):")
    assert signature in out.stdout
    assert "# i = DINT(ki * e)    [DINT @ spring_pi:12:7]" in out.stdout
    assert "    p3 = P[3]  # m\n" in out.stdout  # a parameter slot's name beside it
    # only the helpers the diagram calls are imported
    assert "from blockc.runtime.core import clamp_, div_\n" in out.stdout
    assert "from blockc.runtime.tables import tab1c_\n" in out.stdout
    assert "noise" not in out.stdout and "LINK" not in out.stdout
    compile(out.stdout, "codegen.py", "exec")
    # the served kernel's module: the same kernel with the live run's samples and writes
    served = blockc_cli("codegen", str(EXAMPLES / "spring_pi.blk"), "--live")
    assert served.returncode == 0, served.stderr
    assert "DQ[" not in out.stdout and "DQ[" in served.stdout and signature in served.stdout
    assert served.stdout == blockc.compile_file(EXAMPLES / "spring_pi.blk", live=True).source


def test_dump_prints_the_schedule() -> None:
    out = blockc_cli("dump", str(EXAMPLES / "spring_pi.blk"))
    assert out.returncode == 0, out.stderr
    assert out.stdout == (ROOT / "tests" / "golden" / "spring_pi.dump").read_text()


def test_non_finite_run_exits_1_and_keeps_the_log(tmp_path: Path) -> None:
    model = tmp_path / "blowup.blk"
    model.write_text("diagram blowup\n  frame 10 ms\n  x = INT(x * x, ic = 1)\n  log x\nend\n")
    out_file = tmp_path / "blowup.csv"
    out = blockc_cli("run", str(model), "--duration", "3s", "--out", str(out_file))
    assert out.returncode == 1
    assert f"{model}:3:7: error: the integrator state of INT 'x' became non-finite" in out.stderr
    assert "Traceback" not in out.stderr
    data = np.loadtxt(out_file, delimiter=",", skiprows=1)
    # x' = x^2, x(0) = 1 blows up at t = 1: the kept log ends before that, all finite
    assert 0.9 < data[-1, 0] < 1.1 and np.all(np.isfinite(data))


def test_check_a_library_of_subsystems(tmp_path: Path) -> None:
    out = blockc_cli("check", str(EXAMPLES / "pi_lib.blk"))
    assert out.returncode == 0, out.stderr
    assert "library of 3 subsystems (pi, prefilter, speed_loop)" in out.stdout
    bad = tmp_path / "bad_lib.blk"
    bad.write_text("subsystem bad\n  input u\n  output y\n  y = u + zz\nend\n")
    out = blockc_cli("check", str(bad))
    assert out.returncode == 1 and f"{bad}:4:11: error: unknown name 'zz'" in out.stderr


def test_check_reports_how_each_for_loop_is_emitted(tmp_path: Path) -> None:
    out = blockc_cli("check", str(EXAMPLES / "four_cylinders.blk"))
    assert out.returncode == 0, out.stderr
    assert "four_cylinders.blk:31:5: for j in 0..3: 4 instances, one loop" in out.stdout
    (tmp_path / "c.blk").write_text("diagram c\n  for k in 0..2\n    x[k] = INT(1)\n  end\n"
                                    "  for k in 1..2\n    y[k] = x[k - 1]\n  end\nend\n")
    out = blockc_cli("check", str(tmp_path / "c.blk"))
    assert out.returncode == 0, out.stderr
    assert "c.blk:2:3: for k in 0..2: 3 instances, one loop" in out.stdout
    assert ("c.blk:5:3: for k in 1..2: 2 instances, unrolled: the instances read different "
            "signals from outside the loop") in out.stdout


def test_run_unrolled_gives_the_same_log(tmp_path: Path) -> None:
    logs = []
    for extra in ([], ["--unroll"]):
        out_file = tmp_path / f"run{len(extra)}.npz"
        out = blockc_cli("run", str(EXAMPLES / "four_cylinders.blk"), "--duration", "0.05s",
                         "--out", str(out_file), *extra)
        assert out.returncode == 0, out.stderr
        logs.append(np.load(out_file))
    assert logs[0].files == logs[1].files and len(logs[0].files) > 5
    for name in logs[0].files:
        np.testing.assert_array_equal(logs[0][name], logs[1][name])


def test_ctrl_c_stops_a_sim_run_at_a_frame_boundary_with_its_log_written(tmp_path: Path,
                                                                          spring_pi) -> None:
    """A run of a day simulated, SIGINT once it runs: exit 130, the log up to the stop is
    written, and it is the same run's rows as an uninterrupted one."""
    import signal

    out_file = tmp_path / "run.npz"
    proc = subprocess.Popen([sys.executable, "-m", "blockc", "run", str(EXAMPLES / "spring_pi.blk"),
                             "--duration", "100000s", "--decimate", "10000", "--out",
                             str(out_file)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=ROOT, text=True)
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        while line and "spring_pi: running 100000 s" not in line:  # said after a second
            line = proc.stderr.readline()
        assert "Ctrl-C stops it at a frame boundary and keeps the log" in line, line
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "stopped by SIGINT at t = " in err, err
    log = np.load(out_file)
    n, stopped_at = len(log["t"]), int(log["rt:stopped_at"])
    assert n > 1 and (n - 1) * 10000 < stopped_at <= n * 10000  # every row up to the stop
    assert f"; wrote {out_file} ({n} rows)" in err
    whole = spring_pi.run((n - 1) * 1.0, decimate=10000)
    np.testing.assert_array_equal(log["x"], whole["x"])


def test_a_cold_compile_says_what_it_compiles_and_how_long_it_took(tmp_path: Path) -> None:
    """An empty cache: the compile is announced with the diagram's size, its time is printed,
    and the next cold compile of the same file names the last one's time."""
    env = {**os.environ, "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    run = [sys.executable, "-m", "blockc", "run", str(EXAMPLES / "spring_pi.blk"), "--duration",
           "0.01s"]
    first = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert first.returncode == 0, first.stderr
    assert first.stderr.startswith("compiling spring_pi (7 blocks, 4 states, "), first.stderr
    assert "lines of Python) to machine code\n" in first.stderr
    assert "compiled in " in first.stderr and "last compile" not in first.stderr
    warm = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert warm.returncode == 0 and warm.stderr == ""  # loaded from the cache: nothing said
    for stale in (tmp_path / "cache" / "__pycache__").iterdir():
        stale.unlink()  # numba's machine code gone: a cold compile again
    again = subprocess.run(run, capture_output=True, text=True, timeout=300, env=env)
    assert "to machine code; the last compile took " in again.stderr, again.stderr
