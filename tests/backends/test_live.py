"""A live run (blockc/backends/live.py) without a server: writes staged from another thread
are checked when they arrive and taken together by the kernel at a frame boundary; the polled
sample is of one frame; a run in stretches is the plain run bit for bit until a write; a live
system of parts is refused."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import blockc
from blockc.backends.live import Live

DIAGRAM = """\
diagram live
  frame 1 ms
  param sp = 1.0
  param tau = 20 ms
  param n = 2
  r = sp * STEP(at = 0 s, to = 1)
  y = LAG(r, tau)
  d = DELAY(y, n = n)
  log r, y
end
"""


@pytest.fixture(scope="module")
def program(tmp_path_factory) -> blockc.Program:
    path = tmp_path_factory.mktemp("live") / "live.blk"
    path.write_text(DIAGRAM)
    return blockc.compile_file(path)


def test_a_live_run_without_writes_is_the_plain_run(program) -> None:
    live = Live()
    r = program.run(2.0, live=live)
    assert np.array_equal(r.data, program.run(2.0).data)
    sample = live.sample()  # (polled every 10 ms: the last at frame 2000)
    assert live.frame == 2000 and sample["r"] == 1.0 and sample["y"] == r["y"][2000]
    assert sample["d"] == r["y"][1998]  # (an unlogged signal)


def test_writes_are_checked_on_arrival_and_applied_together(program) -> None:
    live = Live(seconds_per_call=0.05, pace=4.0)  # (0.75 s: the master has time to write)
    with pytest.raises(blockc.BlockcError, match="has not started"):
        live.stage({"sp": 2.0})
    outcome: dict = {}

    def master() -> None:
        while live.frame < 500:
            time.sleep(0.001)
        for bad in ({"tau": -1.0}, {"n": 3.0}, {"nope": 1.0}):
            try:
                live.stage(bad)
            except blockc.BlockcError as exc:
                outcome.setdefault("refused", []).append(exc.message)
        live.stage({"sp": 2.0, "tau": 0.05})  # (one request, two values)

    thread = threading.Thread(target=master)
    thread.start()
    r = program.run(3.0, live=live, params={"sp": 1.0})
    thread.join()
    assert len(outcome["refused"]) == 3
    assert "'tau' must be positive" in outcome["refused"][0]
    assert "cannot change while the run goes" in outcome["refused"][1]
    assert "nope" in outcome["refused"][2]
    [(k, values)] = live.applied
    assert values == {"sp": 2.0, "tau": 0.05} and 500 < k < 3000
    assert (r["r"][:k] == 1.0).all() and (r["r"][k:] == 2.0).all()
    # tau with sp from frame k: the lag's step from there is the one of tau = 50 ms
    y = r["y"][k] + (2.0 - r["y"][k]) * (1 - np.exp(-np.arange(1, 6) * 0.001 / 0.05))
    np.testing.assert_allclose(r["y"][k + 1:k + 6], y, rtol=2e-3)
    assert live.values()["tau"] == 0.05 and not live.running
    with pytest.raises(blockc.BlockcError, match="has ended"):
        live.stage({"sp": 3.0})


def test_a_write_derives_the_parameters_that_follow_from_it(tmp_path) -> None:
    """`area` follows from `bore`: a write of bore changes area from the write's frame on (in
    the run and in the values a master reads); a write of area itself then holds, and a later
    write of bore keeps it. The run's own values (its params=) are the base of every write."""
    path = tmp_path / "derived.blk"
    path.write_text("diagram derived\n  frame 1 ms\n  param bore = 2, gain = 1\n"
                    "  param area = bore ^ 2\n  a = area * gain\n  log a\nend\n")
    program = blockc.compile_file(path)
    live = Live(pace=1.0)
    writes = ({"bore": 3.0}, {"area": 5.0}, {"bore": 4.0})
    seen: list[dict] = []

    def master() -> None:
        for i, values in enumerate(writes):
            while live.frame < 300 * (i + 1):
                time.sleep(0.001)
            live.stage(values)
            deadline = time.monotonic() + 5.0  # (the run takes it at its next call)
            while len(live.applied) <= i and time.monotonic() < deadline:
                time.sleep(0.001)
            seen.append(live.values())

    thread = threading.Thread(target=master)
    thread.start()
    r = program.run(1.5, live=live, params={"gain": 10.0})
    thread.join()
    (k1, _), (k2, _), (k3, _) = live.applied
    assert (r["a"][:k1] == 40.0).all() and (r["a"][k1:k2] == 90.0).all()
    assert (r["a"][k2:k3] == 50.0).all() and (r["a"][k3:] == 50.0).all()
    assert [(v["bore"], v["area"], v["gain"]) for v in seen] == [
        (3.0, 9.0, 10.0), (3.0, 5.0, 10.0), (4.0, 5.0, 10.0)]


def test_a_write_of_a_seed_draws_that_seeds_numbers_from_its_frame(tmp_path) -> None:
    """A NOISE's stream follows its seed: from the frame a write of `seed` lands, the run
    draws what a run of that seed from rest draws there (Block.emit_retune)."""
    path = tmp_path / "noisy.blk"
    path.write_text("diagram noisy\n  frame 1 ms\n  param seed = 1\n"
                    "  u = NOISE(seed = seed)\n  log u\nend\n")
    program = blockc.compile_file(path)
    live = Live(pace=2.0)

    def master() -> None:
        while live.frame < 200:
            time.sleep(0.001)
        live.stage({"seed": 7.0})

    thread = threading.Thread(target=master)
    thread.start()
    r = program.run(0.8, live=live)
    thread.join()
    [(k, _)] = live.applied
    assert 200 <= k < 800
    np.testing.assert_array_equal(r["u"][:k], program.run(0.8)["u"][:k])
    np.testing.assert_array_equal(r["u"][k:], program.run(0.8, params={"seed": 7})["u"][k:])


def test_a_paced_run_keeps_to_the_wall_clock(program) -> None:
    start = time.perf_counter()
    program.run(0.5, live=Live(pace=1.0))
    assert time.perf_counter() - start >= 0.49  # (its last boundary at 0.49 s simulated)


def test_a_live_run_goes_on_from_a_saved_state_paced_from_there(program, tmp_path) -> None:
    """A served run from an operating point is the plain run from it, and its pace counts
    from its own first frame (not from frame 0: it would run flat out to catch up)."""
    program.run(2.0, save_state=tmp_path / "op.npz")
    start = time.perf_counter()
    live = Live(pace=1.0)
    r = program.run(0.5, live=live, initial_state=tmp_path / "op.npz")
    assert time.perf_counter() - start >= 0.49
    assert np.array_equal(r.data, program.run(0.5, initial_state=tmp_path / "op.npz").data)
    assert 2490 <= live.frame <= 2500 and r.t[0] == 2.001  # (polled every 10 ms)


def test_a_live_run_of_a_system_of_parts_runs_its_served_twin(tmp_path) -> None:
    """A live run is of one kernel with the sampling code: a system compiled as parts runs
    its served twin (`for_live`, compiled when first asked for), which logs what the parts
    do and samples what it computes."""
    plant = tmp_path / "p.blk"
    plant.write_text("diagram p\n  frame 1 ms\n  x = ADC(ch = 0, bits = 0)\n"
                     "  v = INT(x, 0)\n  y = DAC(v, ch = 1, bits = 0)\n  log v\nend\n")
    ctl = tmp_path / "c.blk"
    ctl.write_text("diagram c\n  frame 1 ms\n  c = INT(1, 0)\n  u = DAC(1 + c, ch = 0, bits = 0)\n"
                   "end\n")
    system = blockc.compile_system(plant, ctl)
    assert system.system is not None and "DQ[" not in system.generated.parts[0][1].source
    twin = system.for_live()
    assert twin.system is None and twin.options.live and "DQ[" in twin.source
    live = Live()
    served = system.run(0.1, live=live)
    assert np.array_equal(served.data, system.run(0.1).data) and served["plant.v"][-1] > 0
    assert live.frame == 100 and live.sample()["plant.v"] == served["plant.v"][-1]
    assert system.for_live() is twin  # (compiled once)


def test_the_sample_holds_a_for_loops_instances_the_log_does_not_show(tmp_path) -> None:
    """A looped subsystem's signals live in the kernel's arrays (its row blocks): the kernel's
    samples read them there, and the result shows only the log's columns."""
    path = tmp_path / "loop.blk"
    path.write_text("subsystem lagged\n  input u\n  output y\n  y = LAG(u, 20 ms)\nend\n\n"
                    "diagram loop\n  frame 1 ms\n  for k in 0..3\n"
                    "    s[k] = lagged(u = k + 1)\n  end\n  total = sum(s[*].y)\n  log total\n"
                    "end\n")
    program = blockc.compile_file(path)
    live = Live()
    r = program.run(0.5, live=live)
    assert r.names == ["total"] and r.data.shape == (501, 2)
    assert np.array_equal(r.data, program.run(0.5).data)
    every = blockc.compile_file(path, log=["total", "s[*].y"]).run(0.5)
    sample = live.sample()
    assert live.frame == 500
    for k in range(4):
        assert sample[f"s[{k}].y"] == every[f"s[{k}].y"][500], k
    written = program.run(0.5, live=Live(), out=tmp_path / "loop.npz", chunk_rows=37)
    assert written.rows == 501
    with np.load(tmp_path / "loop.npz") as z:  # (the file has the log's columns only)
        assert {k for k in z.files if not k.startswith("meta")} == {"t", "total"}
        np.testing.assert_array_equal(z["total"], r["total"])


def test_two_clients_lists_are_sampled_side_by_side(program) -> None:
    """XCP's DAQ and a console page bind their lists as two clients of one live run: each
    takes its own rows, equal to the log, and one client's new binding leaves the other's."""
    from blockc.backends.live import SampleList

    live = Live(seconds_per_call=0.05, pace=4.0)
    live.bind([SampleList(0, ("y",), prescaler=10)], client="xcp")
    live.bind([SampleList(0, ("r", "y"), prescaler=25)], client="console")
    got: dict = {"xcp": [], "console": []}

    def other() -> None:
        while live.frame < 800:
            time.sleep(0.002)
        got["xcp"] += live.take("xcp")
        live.bind([SampleList(0, ("d",), prescaler=50)], client="xcp")

    thread = threading.Thread(target=other)
    thread.start()
    r = program.run(2.0, live=live)
    thread.join()
    (before,), (after,) = got["xcp"], live.take("xcp")
    (console,) = live.take("console")
    assert list(console.frames) == list(range(0, 2001, 25))  # (untouched by xcp's rebinding)
    assert np.array_equal(console.values[:, 1], r["y"][console.frames])
    assert list(before.frames) == list(range(0, before.frames[-1] + 1, 10))
    assert np.array_equal(before.values[:, 0], r["y"][before.frames])
    assert after.frames[0] > before.frames[-1] and (np.diff(after.frames) == 50).all()
    assert np.array_equal(after.values[:, 0], np.concatenate([[0, 0], r["y"][:-2]])[after.frames])


def test_a_run_no_client_takes_from_does_not_wait_for_it_again(program) -> None:
    """The polled list is drained at every boundary; a client that binds and never takes is
    waited for once (a second), then its oldest rows are dropped and counted."""
    from blockc.backends.live import SampleList

    start = time.perf_counter()
    program.run(30.0, live=Live())  # (3000 boundaries: nobody takes anything)
    alone = time.perf_counter() - start
    live = Live()
    live.bind([SampleList(0, ("y",))], client="idle")
    start = time.perf_counter()
    program.run(30.0, live=live)
    assert time.perf_counter() - start < alone + 5.0  # (one wait of a second, not thousands)
    (kept,) = live.take("idle")
    assert len(kept.frames) >= 1024 and live.dropped == 30001 - len(kept.frames)
    assert kept.frames[-1] == 30000 and (np.diff(kept.frames) == 1).all()
