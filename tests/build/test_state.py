"""Operating points (build/state.py): a run split in two at a saved state is the run in one
piece, bit for bit, for a diagram alone (events on the crank angle, a for loop) and for a
system of separately compiled parts (the bus between them, a noise source); a run from a
state with another seed draws that seed's numbers (a NOISE's stream follows its seed); a state of
another program, of another frame time, or a file that is no state, is refused with a
message; the command line's --save-state and --initial-state."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import blockc
from tests.conftest import EXAMPLES, ROOT


def _split_is_whole(program, tmp_path, total: float, first: float) -> None:
    whole = program.run(total)
    a = program.run(first, save_state=tmp_path / "s.npz")
    b = program.run(total - first, initial_state=tmp_path / "s.npz")
    assert len(a) + len(b) == len(whole) and b.frames == whole.frames
    for name in whole.names:
        np.testing.assert_array_equal(np.concatenate([a[name], b[name]]), whole[name],
                                      err_msg=name)
    np.testing.assert_array_equal(np.concatenate([a.t, b.t]), whole.t)


def test_a_diagram_split_at_a_saved_state_is_the_run_in_one_piece(tmp_path) -> None:
    _split_is_whole(blockc.compile_file(EXAMPLES / "four_cylinders.blk"), tmp_path, 0.2, 0.073)


def test_a_system_split_at_a_saved_state_is_the_run_in_one_piece(parts, tmp_path) -> None:
    plant, ctl = parts
    _split_is_whole(blockc.compile_system(plant, ctl), tmp_path, 1.0, 0.4)


def test_a_merged_system_split_at_a_saved_state_is_the_run_in_one_piece(parts,
                                                                        tmp_path) -> None:
    """One kernel of both parts (a served run's) writes its own input image from the bus:
    the state carries it."""
    plant, ctl = parts
    _split_is_whole(blockc.compile_system(plant, ctl, parts=False), tmp_path, 1.0, 0.4)


def test_a_plain_runs_state_starts_a_served_run_and_the_other_way_round(tmp_path) -> None:
    """A served kernel (with the live run's sampling code) carries the states a plain one
    does: the operating point of one starts the other, bit for bit, and both name the same
    program."""
    from blockc.backends.live import Live

    path = EXAMPLES / "four_cylinders.blk"
    plain, served = blockc.compile_file(path), blockc.compile_file(path, live=True)
    assert plain.source != served.source and plain.content_hash == served.content_hash
    whole = plain.run(0.2)
    for first, then in ((plain, served), (served, plain)):
        a = first.run(0.073, save_state=tmp_path / "s.npz",
                      live=Live() if first is served else None)
        b = then.run(0.2 - 0.073, initial_state=tmp_path / "s.npz",
                     live=Live() if then is served else None)
        for name in whole.names:
            np.testing.assert_array_equal(np.concatenate([a[name], b[name]]), whole[name],
                                          err_msg=name)


NOISY = """subsystem jitter
    input amp
    output y
    param seed = 0
    y = amp * NOISE(kind = gaussian, seed = seed)
end
diagram noisy
    frame 1 ms
    param seed = 3
    for j in 0..2
        c[j] = jitter(amp = j + 1, seed = seed)
    end
    u = NOISE(seed = seed)
    log c[*].y, u
end
"""


def _from_a_state_with_a_seed_is_that_seed_from_rest(program, tmp_path, seed_param: str) -> None:
    """A run from a saved state with another seed draws, at each frame, what a run of that
    seed from rest draws there; with the saved run's seed, it is the run in one piece."""
    program.run(0.3, save_state=tmp_path / "op.npz")  # (saved with the program's own seed)
    noise = [n for n in program.run(0.0).names if n.split(".")[-1] in ("u", "y", "n")]
    assert noise
    runs = {}
    for seed in (3, 8, 9):
        whole = program.run(0.5, params={seed_param: seed})
        on = program.run(0.2, params={seed_param: seed}, initial_state=tmp_path / "op.npz")
        for name in noise:
            np.testing.assert_array_equal(on[name], whole[name][301:], err_msg=name)
        runs[seed] = on
    assert not np.array_equal(runs[8][noise[0]], runs[9][noise[0]])


def test_a_run_from_a_state_draws_its_own_seeds_numbers(tmp_path) -> None:
    (tmp_path / "noisy.blk").write_text(NOISY)
    _from_a_state_with_a_seed_is_that_seed_from_rest(
        blockc.compile_file(tmp_path / "noisy.blk"), tmp_path, "seed")


def test_a_systems_run_from_a_state_draws_its_own_seeds_numbers(parts, tmp_path) -> None:
    plant, ctl = parts
    plant.write_text(plant.read_text().replace("diagram plant\n", "diagram plant\n"
                                               "    param seed = 3\n")
                     .replace("NOISE(seed = 1)", "NOISE(seed = seed)"))
    _from_a_state_with_a_seed_is_that_seed_from_rest(blockc.compile_system(plant, ctl),
                                                     tmp_path, "plant.seed")


def test_a_run_from_a_state_logs_in_step_or_from_its_first_frame(tmp_path) -> None:
    """The same decimation goes on in step with the saved run's (the split run's rows are the
    whole run's); another starts at the run's first frame."""
    program = blockc.compile_file(EXAMPLES / "spring_pi.blk")
    h, n = program.frame, 437  # (the split: frames 0 .. 437, then 438 on)
    whole = program.run(1000 * h, decimate=10)
    a = program.run(n * h, decimate=10, save_state=tmp_path / "s.npz")
    b = program.run((1000 - n) * h, decimate=10, initial_state=tmp_path / "s.npz")
    np.testing.assert_array_equal(np.concatenate([a.data, b.data]), whole.data)
    every = program.run(100 * h, initial_state=tmp_path / "s.npz")
    assert every.t[0] == pytest.approx((n + 1) * h) and len(every) == 100
    np.testing.assert_array_equal(every["x"][440 - (n + 1)::10], b["x"][:10])


def test_a_state_of_another_program_or_frame_or_no_state_is_refused(parts, tmp_path) -> None:
    plant, ctl = parts
    system = blockc.compile_system(plant, ctl)
    system.run(0.1, save_state=tmp_path / "s.npz")
    other = blockc.compile_file(EXAMPLES / "spring_pi.blk")
    with pytest.raises(blockc.BlockcError, match="is the state of another program: diagram "
                                                 "'plant\\+ctl'"):
        other.run(0.1, initial_state=tmp_path / "s.npz")
    changed = tmp_path / "ctl2.blk"
    changed.write_text(ctl.read_text().replace("    k = FRAME()\n", "    k = FRAME()\n"
                                                                 "    z = DINT(e)\n"))
    with pytest.raises(blockc.BlockcError, match="save the state again with this program"):
        blockc.compile_system(plant, changed).run(0.1, initial_state=tmp_path / "s.npz")
    with pytest.raises(blockc.BlockcError, match="saved at frames of 0.001 s"):
        system.run(0.1, frame="0.5 ms", initial_state=tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as saved:  # (the same file, as another blockc wrote it)
        files = {name: saved[name] for name in saved.files}
    meta = json.loads(str(files["meta"]))
    assert meta["blockc"] == blockc.__version__
    np.savez(tmp_path / "old.npz", **{**files, "meta": json.dumps({**meta, "blockc": "0.0.1"})})
    with pytest.raises(blockc.BlockcError, match=r"old.npz is the state of another program: "
                       r"diagram 'plant\+ctl', compiled by blockc 0.0.1 .* save the state "
                       "again with this program"):
        system.run(0.1, initial_state=tmp_path / "old.npz")
    system.run(0.1, initial_state=tmp_path / "s.npz")  # (the file it was made from: taken)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(blockc.BlockcError, match="is not a blockc state file"):
        system.run(0.1, initial_state=tmp_path / "junk.npz")
    with pytest.raises(blockc.BlockcError, match="no state file"):
        system.run(0.1, initial_state=tmp_path / "none.npz")
    with pytest.raises(blockc.BlockcError, match="a state file is an .npz"):
        system.run(0.1, save_state=tmp_path / "s.csv")


def test_the_command_line_saves_and_starts_from_a_state(tmp_path) -> None:
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "blockc", "run",
                               str(EXAMPLES / "spring_pi.blk"), "--quiet", *args], cwd=ROOT,
                              capture_output=True, text=True, timeout=300)

    assert run("--duration", "1s", "--out", str(tmp_path / "whole.npz")).returncode == 0
    first = run("--duration", "0.4s", "--save-state", str(tmp_path / "op.npz"), "--out",
                str(tmp_path / "a.npz"))
    second = run("--duration", "0.6s", "--initial-state", str(tmp_path / "op.npz"), "--out",
                 str(tmp_path / "b.npz"))
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    with np.load(tmp_path / "whole.npz") as w, np.load(tmp_path / "a.npz") as a, \
            np.load(tmp_path / "b.npz") as b:
        for name in ("x", "v"):
            np.testing.assert_array_equal(np.concatenate([a[name], b[name]]), w[name])
    bad = run("--duration", "0.1s", "--initial-state", str(tmp_path / "a.npz"))
    assert bad.returncode == 1 and "is not a blockc state file" in bad.stderr
    assert "Traceback" not in bad.stderr
    hardware = run("--backend", "udp", "--connect", "127.0.0.1:9", "--save-state",
                   str(tmp_path / "hw.npz"))
    assert hardware.returncode == 1 and "are for a sim run" in hardware.stderr


def test_a_scenarios_runs_start_from_its_initial_state(parts, tmp_path) -> None:
    """`initial_state:` in a scenario: each run (here two seeds, and a study's cases) starts
    from the operating point, as the saved run would have gone on; a state of another
    program is one message at the key."""
    from blockc.scenario import load as scenario
    from blockc.scenario import run as experiment
    from blockc.scenario.run import SimRuns
    from blockc.scenario.study import run_study

    text = ("name: op\nplant: plant.blk\ncontroller: ctl.blk\nduration: 0.6 s\n"
            "log: [ctl.e, ctl.u, plant.x, plant.n]\ninitial_state: op.npz\n"
            "outputs:\n  dir: out\n")
    (tmp_path / "op.npz").write_bytes(b"")  # (the key needs a file to load the scenario)
    (tmp_path / "s.yaml").write_text(text)
    scn = scenario.load(tmp_path / "s.yaml")
    scn.initial_state = None
    program = SimRuns(scn).program  # (the scenario's own system: its log, its options)
    whole = program.run(1.0)
    program.run(0.4, save_state=tmp_path / "op.npz")
    exp = experiment.run(scenario.load(tmp_path / "s.yaml"), progress=False)
    r = next(iter(exp.results.values()))
    for name in whole.names:
        np.testing.assert_array_equal(r[name], whole[name][401:], err_msg=name)
    (tmp_path / "st.yaml").write_text(text.replace("name: op", "name: st") +
                                      "sweep:\n  cases:\n    - {ctl.r: 1}\nmetrics:\n"
                                      "  x_end: {final: plant.x}\n")
    study = run_study(scenario.load(tmp_path / "st.yaml"), progress=False)
    assert study.rows[0]["x_end"] == whole["plant.x"][-1]
    other = blockc.compile_file(EXAMPLES / "spring_pi.blk")
    other.run(0.1, save_state=tmp_path / "op.npz")
    with pytest.raises(blockc.BlockcError) as info:
        experiment.run(scenario.load(tmp_path / "s.yaml"), progress=False)
    assert str(info.value).startswith(f"{tmp_path / 's.yaml'}:6:16: ")
    assert "is the state of another program" in str(info.value)
