"""Replicated subsystems: `for k in LO..HI`, indexed names, reductions, and the loop code shape.

The semantics of a for loop are those of its instances written out one by one; the generated
loop over the instances must give the same numbers, bit for bit, as the unrolled code.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import blockc

CYL = """
subsystem cyl
    input theta, load
    output p, pe, q, n, y, nz, a, fl
    param phase = 0 deg
    param gain = 1
    param ch = 0
    ang = wrap(theta - phase, 0 deg, 720 deg)
    p = LAG(gain * load * (1 + cos(ang)), 2 ms)
    pe = DPI(1 - p, kp = 0.5, ki = 20, lo = -2, hi = 2)
    d = DELAY(p, n = 3)
    q = HYST(p - d, on = 0.001, off = -0.001)
    nz = NOISE(amp = 0.1, seed = 3)
    fl = TAB1(ang, x = [0 deg, 360 deg, 720 deg], y = [0, 1, 0])
    a = ADC(ch = ch, bits = 10)
    on cross(ang, 360 deg, wrap = 720 deg)
        n = DELAY(n + 1)
        per = DINT(1) - DELAY(DINT(1))
    end
    every 4 frames offset 1 frames
        y = DINT(p)
    end
    v = DAC(pe, ch = 8 + ch)
end

diagram engine
    frame 100 us
    theta = INT(1500 rpm, wrap = 720 deg)
    load = 1 + 0.5 * SINE(freq = 3 Hz)
    for k in 0..NCYL - 1
        c[k] = cyl(theta = theta, load = load, phase = k * 720 deg / NCYL, gain = 1 + k / 10,
                   ch = k)
    end
    param NCYL = 4
    torque = sum(c[*].p) - mean(c[*].pe)
    hi = max(c[*].p)
    lo = min(c[*].y)
    log theta, c[*].p, c[*].pe, c[*].q, c[*].n, c[*].y, c[*].nz, c[*].a, c[*].fl, torque, hi, \
        lo, c[NCYL - 1].p
end
"""

INPUTS = {"AI0": 1.0, "AI1": -2.0, "AI2": 3.25, "AI3": 7.5}


def _compile(text: str = CYL, **kw) -> blockc.Program:
    return blockc.compile_string(text, "engine.blk", **kw)


@pytest.fixture(scope="module")
def looped() -> blockc.Program:
    return _compile()


def test_a_loop_gives_the_numbers_of_the_unrolled_instances(looped) -> None:
    unrolled = _compile(loops=False)
    assert "for i in range(4)" in looped.source
    assert "for i in range(" not in unrolled.source
    a = looped.run(0.2, inputs=INPUTS)
    b = unrolled.run(0.2, inputs=INPUTS)
    assert a.names == b.names
    np.testing.assert_array_equal(a.data, b.data)
    # and the run did something in every instance: events, tasks, noise, I/O
    for k in range(4):
        # one event per cycle where the instance's angle passes 360 deg; n counts the events
        # before the latest one (a DELAY of its own count)
        ang = np.mod(np.degrees(a["theta"]) - 180.0 * k, 720.0)
        events = int(np.sum((ang[:-1] < 360.0) & (ang[1:] >= 360.0)))
        assert events >= 2  # 0.2 s at 1500 rpm is 2.5 engine cycles
        assert a[f"c[{k}].n"][-1] == events - 1
        assert np.ptp(a[f"c[{k}].y"]) > 0
    assert len({a[f"c[{k}].nz"][-1] for k in range(4)}) == 4  # a stream per instance
    for k in range(4):  # each instance's DAC writes its own channel
        assert a.outputs[f"AO{8 + k}"] == b.outputs[f"AO{8 + k}"]
        assert a.outputs[f"AO{8 + k}"] == pytest.approx(a[f"c[{k}].pe"][-1], abs=20 / 1024)
    assert len({a.outputs[f"AO{8 + k}"] for k in range(4)}) == 4


def test_a_row_only_the_log_reads_is_stored_in_the_logged_frames(looped) -> None:
    """A template output that only its own iteration reads (through its local) and the log is
    stored to its row in a logged frame only, and not in a Runge-Kutta stage; every logged
    frame still logs that frame's values: a decimated log is the full log's rows, every
    third, and so is a run of the diagram as one part (whose logged frame is the loop's
    flag)."""
    # (the store of a scalar loop's body, or of a vectorized one's: codegen/lanes.py)
    assert re.search(r"if countdown == 0:( s\d+\[i\] = o\d+|\n +wst_\(s\d+, 0, o\d+w\))",
                     looped.source)
    assert re.search(r"^ +(s\d+\[i\] = o\d+|wst_\(s\d+, 0, o\d+w\))$", looped.source,
                     re.M)  # (a row read elsewhere)
    whole = looped.run(0.2, inputs=INPUTS)
    for decimate in (3, 7):
        every = looped.run(0.2, inputs=INPUTS, decimate=decimate)
        np.testing.assert_array_equal(every.data, whole.data[::decimate])


def test_instances_differ_by_their_parameters_and_index(looped) -> None:
    r = looped.run(0.05, inputs=INPUTS)
    # each instance's ADC reads its own channel (10 bits over +-10 V: within one LSB)
    lsb = 20.0 / 1024
    for k in range(4):
        assert abs(r[f"c[{k}].a"][0] - INPUTS[f"AI{k}"]) <= lsb
    # each instance's table reads its own phase-shifted angle (phase k * 180 deg)
    for k in range(4):
        ang = np.mod(np.degrees(r["theta"]) - 180.0 * k, 720.0)
        np.testing.assert_allclose(r[f"c[{k}].fl"], np.interp(ang, [0, 360, 720], [0, 1, 0]),
                                   rtol=0, atol=1e-9)
    # reductions are the sums, means and extremes of the instances, in index order
    p = np.stack([r[f"c[{k}].p"] for k in range(4)])
    pe = np.stack([r[f"c[{k}].pe"] for k in range(4)])
    total = ((p[0] + p[1]) + p[2]) + p[3]
    mean = (((pe[0] + pe[1]) + pe[2]) + pe[3]) / 4.0
    np.testing.assert_array_equal(r["torque"], total - mean)
    np.testing.assert_array_equal(r["hi"], p.max(axis=0))
    np.testing.assert_array_equal(r["c[3].p"], p[3])


def test_per_instance_parameters_change_without_recompiling(looped) -> None:
    base = looped.run(0.05, inputs=INPUTS)
    kernel = looped.kernel
    changed = looped.run(0.05, inputs=INPUTS, params={"c[2].gain": 3.0})
    assert looped.kernel is kernel
    for k in (0, 1, 3):
        np.testing.assert_array_equal(changed[f"c[{k}].p"], base[f"c[{k}].p"])
    assert not np.array_equal(changed["c[2].p"], base["c[2].p"])
    # the same change in the unrolled program gives the same numbers
    unrolled = _compile(loops=False).run(0.05, inputs=INPUTS, params={"c[2].gain": 3.0})
    np.testing.assert_array_equal(changed.data, unrolled.data)


def _shape(source: str) -> str:
    """The code with every number replaced: what is left is its shape."""
    return re.sub(r"\d+", "#", source)


@pytest.mark.parametrize("n", [2, 16])
def test_the_generated_code_does_not_grow_with_the_number_of_instances(n) -> None:
    text = re.sub(r"    log theta.*?\n(?=end)", "    log torque, hi, lo\n", CYL, flags=re.S)
    four = _compile(text)
    other = _compile(text, NCYL=n)  # a structural parameter: the loop bound
    assert four.source.count("for i in range(4)") > 5
    assert len(other.source.splitlines()) == len(four.source.splitlines())
    # Only numbers differ (loop bounds, slot and channel numbers), except the tuples of the
    # instances' I/O channels and noise streams, which hold one number per instance.
    strip = re.compile(r"np\.array\(\([\d, ]*\), dtype")
    assert _shape(strip.sub("CONSTS", four.source)) == _shape(strip.sub("CONSTS", other.source))
    r = other.run(0.01, inputs=INPUTS)
    assert np.all(np.isfinite(r["torque"])) and np.ptp(r["torque"]) > 0


def test_loop_instances_match_hand_written_instances() -> None:
    """The for loop means its instances written out one by one."""
    sub = """
subsystem lagk
    input u
    output y
    param tau = 0.1 s
    param gain = 1
    y = LAG(gain * u, tau) + DELAY(u, n = 2)
end
"""
    looped = _compile(sub + """
diagram d
    u = STEP(0.01 s)
    for k in 1..3
        f[k] = lagk(u = u, tau = 0.05 s * k, gain = k)
    end
    s = sum(f[*])
    log f[1], f[2], f[3], s
end
""")
    written = _compile(sub + """
diagram d
    u = STEP(0.01 s)
    f1 = lagk(u = u, tau = 0.05 s * 1, gain = 1)
    f2 = lagk(u = u, tau = 0.05 s * 2, gain = 2)
    f3 = lagk(u = u, tau = 0.05 s * 3, gain = 3)
    s = f1 + f2 + f3
    log f1, f2, f3, s
end
""")
    a, b = looped.run(0.3), written.run(0.3)
    np.testing.assert_array_equal(a.data[:, 1:], b.data[:, 1:])
    t = 0.3 - 0.01
    for k in (1, 2, 3):
        assert a[f"f[{k}]"][-1] == pytest.approx(k * (1 - math.exp(-t / (0.05 * k))) + 1.0,
                                                 rel=1e-9)


def test_coupled_instances_fall_back_to_unrolled_code() -> None:
    # y[k] reads x of another loop at another index; z[k] reads the next instance of its own loop
    prog = _compile("""
diagram chain
    frame 1 ms
    for k in 0..3
        x[k] = INT(1 + k)
    end
    for k in 1..3
        y[k] = x[k] + x[k - 1]
    end
    for k in 0..3
        z[k] = INT(1 + k + 0 * z[mod(k + 1, 4)])
    end
    log y[*], x[*], z[*]
end
""")
    assert [r.unrolled for r in prog.ir.replicas] == [
        "", "the instances read different signals from outside the loop (to be one loop, put "
            "those definitions in the same for loop)",
        "an instance reads a signal of another instance"]
    assert prog.source.count("for i in range(4)") >= 1  # x is still looped
    r = prog.run(0.1)
    for k in (1, 2, 3):
        np.testing.assert_allclose(r[f"y[{k}]"], (2 * k + 1) * r["t"], rtol=0, atol=1e-12)
    for k in range(4):
        np.testing.assert_allclose(r[f"z[{k}]"], (1 + k) * r["t"], rtol=0, atol=1e-12)


def test_a_fault_names_the_instance() -> None:
    prog = _compile("""
diagram blow
    frame 1 ms
    for k in 0..3
        x[k] = INT(1 + k * (3 - k) * (k - 1) / 2 * 1e5 * x[k])  # grows fast for k = 2 only
    end
end
""")
    with pytest.raises(blockc.SimulationError) as info:
        prog.run(0.1)
    assert "INT 'x[2]'" in str(info.value)
    kept = info.value.result
    assert np.all(np.isfinite(kept["x[1]"])) and kept["x[1]"][-1] > 0


def test_a_log_request_takes_every_instance_with_star(looped) -> None:
    """`--log c[*].p` (and `log=` in the API) stands for c[0].p .. c[3].p in index order, as in a
    log statement; a pattern that matches nothing is an unknown signal."""
    prog = _compile(log=["theta", "c[*].p", "torque"])
    r = prog.run(0.01)
    assert r.names == ["theta", "c[0].p", "c[1].p", "c[2].p", "c[3].p", "torque"]
    np.testing.assert_array_equal(r["c[2].p"], looped.run(0.01)["c[2].p"])
    with pytest.raises(blockc.BlockcError, match=r"unknown signal 'c\[\*\]\.nope'"):
        _compile(log=["c[*].nope"])
