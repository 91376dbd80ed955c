"""The kernel's samples (codegen/sampling.py) and the host's ring (backends/samples.py): a list
bound to an event is sampled at the frames the event fires, each row equal to the run's own
log at that frame, for the frame, `every` tasks, `on` events and each cylinder's event of a for
loop; a binding changes from the next frame; rows the host did not take in time are counted,
never returned; a run without a binding samples nothing and computes what it did."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.backends.samples import MAX_LISTS, SampleList, SampleRing

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def crank() -> blockc.Program:
    return blockc.compile_file(ROOT / "models" / "examples" / "crank_events.blk", live=True)


@pytest.fixture(scope="module")
def cylinders() -> blockc.Program:
    return blockc.compile_file(ROOT / "models" / "examples" / "four_cylinders.blk", live=True)


def _run(program: blockc.Program, ring: SampleRing, frames: int, k0: int = 0,
         run=None) -> tuple[np.ndarray, object]:
    """Frames k0 .. frames - 1 of `program` with `ring`, logging every frame."""
    if run is None:
        IN = np.zeros(program.image_size)
        run = program.start_run(program._P, program.frame, IN, np.zeros_like(IN),
                                program.hooks.idle_args(), (), None, None, ring)
    LOG = np.empty((frames - k0, len(program.log_names) + 1))
    call = run.call(k0, frames, 1, LOG)
    assert call.status == -1 and call.rows == frames - k0
    return LOG, run


def _column(program: blockc.Program, log: np.ndarray, name: str) -> np.ndarray:
    return log[:, 1 + program.log_names.index(name)]


def test_the_events_are_the_frame_and_each_task(crank) -> None:
    events = crank.events
    assert [e.name.split(" at ")[0] for e in events] == ["frame", "on cross", "every 10 frames"]
    assert [e.period for e in events] == [1, 0, 10]
    assert events[1].span.line == 11 and events[2].span.line == 16


def test_each_list_is_sampled_when_its_event_fires_and_equals_the_log(crank) -> None:
    ring = SampleRing(crank.generated.image.address, len(crank.events))
    ring.bind([SampleList(0, ("theta", "cycles"), prescaler=7),
               SampleList(1, ("period", "late", "theta")),
               SampleList(2, ("rpm_est",))])
    log, _ = _run(crank, ring, 3001)
    frame, on_cross, every = ring.take()
    assert list(frame.frames) == list(range(0, 3001, 7))  # (the first firing sampled)
    assert list(every.frames) == list(range(0, 3001, 10))
    # the on event fires once per cycle (800 frames at 0.9 deg a frame): the frames its task's
    # counter changes, after the first event (the counter is a DELAY: 0 there too)
    fired = np.flatnonzero(np.diff(_column(crank, log, "cycles"))) + 1
    assert list(on_cross.frames) == [fired[0] - 800, *fired] and len(fired) == 3
    for taken, names in ((frame, ("theta", "cycles")), (on_cross, ("period", "late", "theta")),
                         (every, ("rpm_est",))):
        for j, name in enumerate(names):
            assert np.array_equal(taken.values[:, j], _column(crank, log, name)[taken.frames])
    assert ring.lost == 0 and ring.take()[0].frames.size == 0  # (taken once)


def test_a_cylinders_event_in_a_for_loop_is_an_event_of_its_own(cylinders) -> None:
    names = [e.name for e in cylinders.events]
    assert len(names) == 5 and names[1].startswith("on cross at ") and names[1].endswith("[j=0]")
    assert names[4].endswith("[j=3]")
    ring = SampleRing(cylinders.generated.image.address, len(cylinders.events))
    ring.bind([SampleList(1 + j, (f"cyl[{j}].p_atdc", f"cyl[{j}].p", "theta"))
               for j in range(4)])
    log, _ = _run(cylinders, ring, 2001)  # (0.2 s: 2.5 revolutions, each cylinder fires)
    taken = ring.take()
    for j, rows in enumerate(taken):
        p_atdc = _column(cylinders, log, f"cyl[{j}].p_atdc")
        fired = np.flatnonzero(np.diff(p_atdc)) + 1
        assert len(rows.frames) >= 1 and set(fired) <= set(rows.frames)
        assert np.array_equal(rows.values[:, 0], p_atdc[rows.frames])  # (a row block's value)
        assert np.array_equal(rows.values[:, 1], _column(cylinders, log, f"cyl[{j}].p")[
            rows.frames])
    assert len({tuple(r.frames) for r in taken}) == 4  # (four events, four sets of frames)


def test_a_new_binding_holds_from_the_next_call_and_old_rows_are_not_taken(crank) -> None:
    ring = SampleRing(crank.generated.image.address, len(crank.events))
    ring.bind([SampleList(0, ("theta",), prescaler=100)])
    log1, run = _run(crank, ring, 1000)
    ring.bind([SampleList(0, ("cycles",), prescaler=250)])  # (before taking: those are gone)
    log2, _ = _run(crank, ring, 2000, k0=1000, run=run)
    (taken,) = ring.take()
    assert list(taken.frames) == [1000, 1250, 1500, 1750]
    assert np.array_equal(taken.values[:, 0], _column(crank, log2, "cycles")[::250])


def test_rows_not_taken_in_time_are_counted_lost_never_returned_torn(crank) -> None:
    ring = SampleRing(crank.generated.image.address, len(crank.events), rows=64)
    ring.bind([SampleList(0, ("theta",))])
    log, _ = _run(crank, ring, 1000)
    (taken,) = ring.take()
    assert ring.lost == 1000 - 64 and list(taken.frames) == list(range(1000 - 64, 1000))
    assert np.array_equal(taken.values[:, 0], _column(crank, log, "theta")[taken.frames])


def test_sampling_changes_nothing_of_the_run_and_no_binding_samples_nothing(crank) -> None:
    plain = crank.run(0.5).data
    ring = SampleRing(crank.generated.image.address, len(crank.events))
    log, _ = _run(crank, ring, 5001)
    assert ring.DQ[2] == 0 and ring.take() == [] and np.array_equal(log, plain)
    ring.bind([SampleList(e, tuple(crank.generated.image.address)) for e in range(3)])
    log, _ = _run(crank, ring, 5001)
    assert ring.DQ[2] > 5001 and np.array_equal(log, plain)


def test_lists_the_ring_cannot_hold_are_refused_and_change_nothing(crank) -> None:
    ring = SampleRing(crank.generated.image.address, len(crank.events))
    ring.bind([SampleList(0, ("theta",))])
    for bad in ([SampleList(3, ("theta",))], [SampleList(0, ("nope",))],
                [SampleList(0, ("theta",), prescaler=0)],
                [SampleList(0, ("theta",))] * (MAX_LISTS + 1)):
        with pytest.raises(blockc.BlockcError):
            ring.bind(bad)
    assert ring.lists == [SampleList(0, ("theta",))]


def test_the_row_a_running_kernel_may_be_writing_is_never_taken(crank) -> None:
    """The ring as the kernel leaves it mid-row: four rows written in a ring of four, the
    kernel (in its call) writing the fifth over the first: the first is not returned."""
    from blockc.runtime.sampling import IN_CALL, WRITTEN

    ring = SampleRing(crank.generated.image.address, len(crank.events), rows=4)
    ring.bind([SampleList(0, ("theta",))])
    control = ring.DQ[0]
    for k in range(4):
        ring.DR[k, :4] = (k, 0, control, 10.0 * k)
    ring.DQ[WRITTEN], ring.DQ[IN_CALL] = 4, 1
    ring.DR[0, 0] = 4  # (row 4's frame written, its value not yet)
    (taken,) = ring.take()
    assert list(taken.frames) == [1, 2, 3] and list(taken.values[:, 0]) == [10.0, 20.0, 30.0]
    assert ring.lost == 1
