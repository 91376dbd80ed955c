"""A large diagram cut into segments compiled on their own (passes/partition.py,
codegen/segments.py): the same numbers as its one kernel, bit for bit, with every method's
stages; feedback loops kept whole; a run split at a saved state; a fault located as in the one
kernel; what is not cut; an edit that compiles only its own segment again."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.backends.live import Live
from blockc.build.front import Options, compile_front
from blockc.build.parts import SystemKernel
from blockc.codegen.part import SystemModule
from blockc.program import Program


def chain(cells: int, method: str) -> str:
    """Cells of varied blocks, each reading the one before: continuous states on the path
    (INT, LAG), a table, limits, a boolean that crosses, a delay line, a noise stream, a
    discrete integrator, I/O, a feedback loop through three cells (x1 <- x3), and two tasks
    whose outputs later cells read: one every 4 frames, one on an event (a count, the time
    between events, where in the frame it happened)."""
    lines = [f"diagram chain{cells}", "  frame 1 ms", f"  method {method}",
             "  param kp = 2.0, tau = 0.05, ki = 0.1, gain = 1.0, blow = 0",
             "  r = STEP(at = 5 ms, to = 1.0) + ADC(ch = 0, bits = 0)"]
    prev = "r"
    for i in range(cells):
        back = f" - 0.1 * x{i + 2}" if i == 1 else ""  # (a loop over cells 1..3)
        blow = " * 10 ^ blow" if i == cells - 1 else ""  # (the last cell's fault, on demand)
        lines += [
            f"  e{i} = {prev} - x{i}{back}",
            f"  u{i} = LIMIT(kp * e{i}, -1, 1)",
            f"  x{i} = INT((u{i} - x{i}) / tau{blow})",
            f"  y{i} = TAB1(x{i}, x = [-1, 0, 0.5, 1], y = [-1, 0, 0.7, 1]) * gain",
            f"  on{i} = y{i} > 0.3",
            f"  l{i} = LAG(IF(on{i}, y{i}, 0.5 * y{i}), tau = 20 ms)",
            f"  z{i} = DINT(ki * l{i}) + DELAY(y{i}, n = 3)",
        ]
        if i == 2 and cells > 5:
            lines += ["  every 4 frames offset 1 frames", "    held = l2 * 2", "  end",
                      "  on rise(on2)", "    count = DELAY(count) + 1", "    period = DINT(1)",
                      "    where = frac", "  end"]
        if i == 5:
            lines[-7] += " - 0.01 * held + 0.001 * count + 0.1 * where"
        prev = f"l{i}"
    lines += ["  n = NOISE(seed = 3)",
              f"  out = DAC(z{cells - 1} + 0.01 * n, ch = 1, bits = 0)", "end", ""]
    return "\n".join(lines)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("segments")


def _pair(folder: Path, method: str, cells: int = 6, blocks: int = 20, text: str | None = None
          ) -> tuple[Program, Program]:
    path = folder / f"chain_{method}_{cells}.blk"
    path.write_text(text or chain(cells, method))
    return Program(path, segment_blocks=blocks), Program(path, parts=False)


@pytest.fixture(scope="module")
def rk4(folder) -> tuple[Program, Program]:
    return _pair(folder, "rk4")


@pytest.mark.parametrize("method", ["rk2", "rk4"])  # (ab2, without stages: below)
def test_a_cut_diagram_runs_as_its_one_kernel_bit_for_bit(folder, rk4, method) -> None:
    cut, one = rk4 if method == "rk4" else _pair(folder, method)
    g = cut.generated
    assert isinstance(g, SystemModule) and g.owners is not None and len(g.parts) >= 3
    assert not isinstance(one.generated, SystemModule)
    assert cut.log_names == one.log_names and len(cut.log_names) > 7 * 6 + 3  # (every signal)
    following = [(n.name, sig) for n in cut.ir.nodes for sig in n.after]
    assert {name for name, _ in following} >= {"count", "period", "where"}
    assert all(g.owners[name] == g.owners[sig] for name, sig in following)  # (an event task's
    # nodes: in its detector's segment)
    assert g.owners["held"] < g.owners["e5"]  # (a task's output crosses)
    assert len(set(g.owners[name] for name in cut.log_names)) == len(g.parts)
    for decimate in (1, 3):
        a = cut.run(0.4, decimate=decimate, inputs={"AI0": 0.25})
        b = one.run(0.4, decimate=decimate, inputs={"AI0": 0.25})
        assert a.names == b.names and a.data.shape == b.data.shape
        assert np.array_equal(a.data, b.data)
        assert a.outputs == b.outputs
    assert np.ptp(a.data[:, a.names.index("x5") + 1]) > 0.1  # (the chain's end moves)
    assert a["count"][-1] > 0 and np.ptp(a["held"]) > 0  # (the tasks run)
    from blockc.passes.partition import cut as cut_of

    pieces = cut_of(cut.ir, cut.schedule, 20, least=0)
    crossing = sum(len(segment.exports) for segment in pieces.segments)
    assert pieces.staged and g.cross_size == pieces.size
    # (a signal of the path crosses with a value per evaluation: 4 for rk4, 2 for rk2)
    per_frame = {"rk2": 2, "rk4": 4}[method]
    assert pieces.size == crossing + (per_frame - 1) * len(pieces.staged)


@pytest.mark.parametrize("method", ["ab2", "rk2", "rk4"])
def test_a_segment_of_the_path_without_states_has_its_stages(folder, method) -> None:
    """The middle segment (b and a time source) holds no state: it still evaluates the path at
    each Runge-Kutta stage, where the last segment's integrators read it."""
    path = folder / f"stateless_{method}.blk"
    path.write_text(f"diagram stateless\n  frame 1 ms\n  method {method}\n  x = INT(1)\n"
                    "  a = 2 * x\n  b = 3 * a\n  w = SINE(freq = 5)\n  y = INT(b + w)\n"
                    "  z = INT(y)\nend\n")
    cut, one = Program(path, segment_blocks=2), Program(path, parts=False)
    assert cut.generated.owners == {"x": 0, "a": 0, "b": 1, "w": 1, "y": 2, "z": 2}
    a, b = cut.run(0.05), one.run(0.05)
    assert np.array_equal(a.data, b.data) and b["z"][-1] > 0


def test_a_feedback_loop_stays_in_one_segment_and_segments_read_only_earlier_ones(rk4) -> None:
    from blockc.passes.partition import cut as cut_of

    program = rk4[0]
    owners = program.generated.owners
    loop = [f"{s}{i}" for i in (1, 2) for s in ("e", "u", "x", "y", "on", "l")]
    loop += ["e3", "u3", "x3"]  # (x3 feeds e1 back)
    assert len({owners[name] for name in loop}) == 1 and len(loop) > 10  # (segments of 20)
    pieces = cut_of(program.ir, program.schedule, 20, least=0)
    assert [owners[n.name] for seg in pieces.segments for n in seg.nodes] == sorted(
        owners[n.name] for seg in pieces.segments for n in seg.nodes)
    for s, segment in enumerate(pieces.segments):
        assert all(owners[sig] < s for sig in segment.imports)


def test_a_run_split_at_a_saved_state_is_the_run_in_one_piece(rk4, tmp_path) -> None:
    from tests.build.test_state import _split_is_whole

    _split_is_whole(rk4[0], tmp_path, 0.3, 0.1234)


def test_a_state_of_the_cut_diagram_is_refused_by_its_one_kernel_saying_why(rk4,
                                                                           tmp_path) -> None:
    cut, one = rk4
    cut.run(0.01, save_state=tmp_path / "op.npz")
    with pytest.raises(blockc.BlockcError) as info:
        one.run(0.01, initial_state=tmp_path / "op.npz")
    n = len(cut.generated.parts)
    assert f"it was saved by the diagram cut in {n} segments, this run compiles it as one " \
           "kernel (a run served with --xcp or --console is one kernel)" in str(info.value)


def test_a_fault_in_a_later_segment_is_located_as_in_the_one_kernel(rk4) -> None:
    cut, one = rk4
    assert cut.generated.owners["x5"] == len(cut.generated.parts) - 1
    said = []
    for program in (cut, one):
        with pytest.raises(blockc.SimulationError) as info:
            program.run(1.0, params={"blow": 400})  # (x5's derivative: infinite)
        said.append((str(info.value), info.value.result.data))
    line = Path(cut.ir.file).read_text().splitlines().index("  x5 = INT((u5 - x5) / tau * "
                                                             "10 ^ blow)") + 1
    assert said[0][0] == said[1][0] and said[0][0].startswith(f"{cut.ir.file}:{line}:8: ")
    assert "the integrator state of INT 'x5' became non-finite at t = 0.001 s" in said[0][0]
    assert len(said[0][1]) == 1 and np.array_equal(said[0][1], said[1][1], equal_nan=True)


@pytest.mark.parametrize("check_finite", ["states", "all"])
def test_of_two_faults_in_one_frame_the_first_in_the_diagrams_order_is_named(
        folder, check_finite) -> None:
    """The loop a <-> b is one segment, c the next; b and c become infinite in the same frame.
    The one kernel checks a, c, b (its order) and names c: so must the segments. With every
    signal checked (`--check-finite all`), a segment checks its own outputs, not the values it
    reads from the segments before."""
    path = folder / "order.blk"
    path.write_text("diagram order\n  frame 1 ms\n  method euler\n  param g = 0\n"
                    "  a = INT(b)\n  c = INT(10 ^ g)\n  b = INT(10 ^ g - a)\n  d = INT(c)\n"
                    "  e = INT(d)\nend\n")
    cut = Program(path, segment_blocks=2, check_finite=check_finite)
    one = Program(path, parts=False, check_finite=check_finite)
    assert cut.generated.owners == {"a": 0, "b": 0, "c": 1, "d": 1, "e": 2}
    assert len(cut.generated.checks) == len(one.generated.checks) == (
        10 if check_finite == "all" else 5)
    said = []
    for program in (cut, one):
        with pytest.raises(blockc.SimulationError) as info:
            program.run(0.1, params={"g": 400})
        said.append(str(info.value))
    assert said[0] == said[1] and "INT 'c' became non-finite at t = 0.001 s" in said[0]


def _looped(cells: int) -> str:
    """The chain with a for loop: its replicas are one loop in the code, which no cut splits
    (`g[j]`: a row that only the log reads)."""
    return chain(cells, "rk2").replace(
        "  n = NOISE(seed = 3)", "  for j in 0..3\n    q[j] = INT(l1 - q[j])\n"
        "    g[j] = 2 * q[j] + l1\n  end\n  n = NOISE(seed = 3)")


def test_a_small_diagram_is_one_kernel_and_a_large_one_that_cannot_be_cut_one_part(
        folder) -> None:
    for name, text, blocks, parts in (("looped", _looped(4), 5, 1), ("small", chain(8, "rk2"),
                                                                       None, 0)):
        path = folder / f"{name}.blk"
        path.write_text(text)
        front = compile_front(path, {}, Options(parts=True, segment_blocks=blocks))
        generated = front.generated
        assert (len(generated.parts) if isinstance(generated, SystemModule) else 0) == parts, \
            name
    looped = compile_front(folder / "looped.blk", {}, Options(parts=True, segment_blocks=5))
    assert looped.generated.segments == 1 and looped.generated.labels == ["the diagram"]


def test_a_large_diagram_as_one_part_runs_as_its_one_kernel_bit_for_bit(folder,
                                                                         tmp_path) -> None:
    path = folder / "looped_run.blk"
    path.write_text(_looped(4))
    part, one = Program(path, segment_blocks=5), Program(path, parts=False)
    assert isinstance(part.generated, SystemModule) and len(part.generated.parts) == 1
    assert "for i in range(4)" in part.source  # (the loop kept: not unrolled by a cut)
    a, b = part.run(0.3), one.run(0.3)
    assert a.names == b.names and "q[3]" in a.names and len(a.names) > 30
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # g's row is stored in a logged frame only (the part's flag): a decimated log is still
    # the full log's rows
    assert re.search(r"if log_now:( s\d+\[i\] = o\d+|\n +wst_\(s\d+, 0, o\d+w\))", part.source)
    np.testing.assert_array_equal(part.run(0.3, decimate=7).data, a.data[::7])
    from tests.build.test_state import _split_is_whole

    _split_is_whole(part, tmp_path, 0.3, 0.1234)  # (a run split at a saved state)
    with pytest.raises(blockc.BlockcError, match="it was saved by the diagram as one part, "
                       "this run compiles it as one kernel"):
        one.run(0.01, initial_state=tmp_path / "s.npz")


def test_blockc_check_says_in_how_many_segments_a_diagram_compiles(folder) -> None:
    from blockc.build.check import check

    big, small = folder / "big.blk", folder / "small.blk"
    big.write_text(chain(80, "rk2"))
    small.write_text(chain(6, "rk2"))
    report = check(big)
    front = compile_front(big, {}, Options(parts=True))  # (what a run compiles: the same cut)
    assert report.blocks >= 500 and report.segments == len(front.generated.parts) >= 3
    assert f", compiled in {report.segments} segments\n" in report.summary()
    assert check(small).segments == 0 and ", compiled in" not in check(small).summary()
    middle = folder / "middle.blk"  # (two segments' worth, but under the 500 a cut needs)
    middle.write_text(chain(30, "rk2"))
    report = check(middle)
    assert 2 * 125 <= report.blocks < 500 and report.segments == 0
    assert not isinstance(compile_front(middle, {}, Options(parts=True)).generated,
                          SystemModule)


def test_an_edit_compiles_only_its_own_segment_again(folder, rk4) -> None:
    path = folder / "chain_rk4_6.blk"
    edited = folder / "edited.blk"
    text = path.read_text()
    edited.write_text(text.replace("  l5 = LAG(", "  l5 = 2 * LAG("))  # (the last cell)

    def cold(p: Path) -> list[str]:
        front = compile_front(p, {}, Options(parts=True, segment_blocks=20))
        return SystemKernel(front.generated).cold_parts()

    assert cold(path) == []  # (compiled by the fixture)
    n = len(rk4[0].generated.parts)
    assert cold(edited) == [f"segment {n} of {n}"]


def test_a_live_run_of_segments_runs_its_one_kernel_twin(rk4) -> None:
    """A live run is of one kernel: a cut program's (`for_live`) logs what the segments and
    the one kernel do, and the server describes that kernel, not the segments."""
    from blockc.xcp.serve import serve

    cut, one = rk4
    twin = cut.for_live()
    assert twin.system is None and twin.log_names == one.log_names
    live = Live()
    served = cut.run(0.05, live=live)
    np.testing.assert_array_equal(served.data, one.run(0.05).data)
    assert live.frame == 50 and live.sample()["l5"] == served["l5"][-1]
    server = serve(cut, Live())
    try:
        assert server.daq.map.name == cut.ir.name and len(server.daq.map.signals) > 7 * 6
    finally:
        server.close()
