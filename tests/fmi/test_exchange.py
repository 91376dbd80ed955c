"""Model-exchange FMUs in a diagram (`b = FMU("ball.fmu", "model exchange")`,
blocks/fmu_exchange.py, runtime/fmi_exchange.py), FMI 2.0 and 3.0: their states integrated by
the diagram's own method (the same numbers as the diagram's own integrator of the same
equation), their outputs in the frame they are evaluated at, a direct feedthrough an algebraic
loop where it closes one, events at frame boundaries (a bounce, a kick at a time event, the
wish to end), a failure a located stop with the FMU's message; in a system, part by part."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc
from blockc.blocks import fmu_exchange
from blockc.runtime import fmi_exchange
from tests.fmus.build import build
from tests.test_errors import assert_at


@pytest.fixture(scope="module", params=["lag2", "lag3"])
def lag(request, tmp_path_factory):
    return build(request.param, tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="module", params=["ball2", "ball3"])
def ball(request, tmp_path_factory):
    return build(request.param, tmp_path_factory.mktemp("fmus"))


def _diagram(fmu, body: str, method: str = "rk4") -> str:
    return f"diagram d\n  frame 1 ms\n  method {method}\n  {body}\nend\n".replace("FMU_FILE",
                                                                                str(fmu))


def test_the_reasons_an_fmu_stops_are_the_same_numbers_in_both_layers() -> None:
    for name in ("WHY_FAILED", "WHY_TERMINATE", "WHY_ITERATIONS", "EVENT_ITERATIONS"):
        assert getattr(fmu_exchange, name) == getattr(fmi_exchange, name), name


@pytest.mark.parametrize("method", ["euler", "ab2", "rk2", "rk4"])
def test_an_fmus_state_is_integrated_as_the_diagrams_own_bit_for_bit(lag, method) -> None:
    """The lag's state, integrated by the diagram's method from the FMU's derivative at each
    stage, is the number an INT of the same derivative gives (the same arithmetic: (u - y)/T
    in C and in the kernel); its output e = u - y is seen in the same frame."""
    program = blockc.compile_string(_diagram(
        lag, 'u = STEP(at = 0.1 s, to = 2)\n'
             '  g = FMU("FMU_FILE", "model exchange", u = u, T = 0.05)\n'
             '  y = g.y\n  e = g.e\n  own = INT((u - own) / 0.05)\n  log u, y, e, own',
        method), "d.blk")
    r = program.run(0.5)
    np.testing.assert_array_equal(r["y"], r["own"])
    np.testing.assert_array_equal(r["e"], r["u"] - r["y"])  # (feedthrough: this frame's u)
    assert r["e"][100] == 2.0 and r["y"][100] == 0.0
    if method == "rk4":  # and near the exact step response
        t = r.t - 0.1
        exact = np.where(t >= 0, 2 * (1 - np.exp(-np.maximum(t, 0) / 0.05)), 0.0)
        assert np.abs(r["y"] - exact).max() < 2e-9


def test_a_feedback_through_the_state_is_no_loop_and_through_a_feedthrough_is_one(lag) -> None:
    """u = 1 - y feeds back the state: dy/dt = (1 - 2y)/T, y = (1 - exp(-2t/T))/2 (RK4's
    global error at h/T' = 0.04 is a few 1e-9), an INT of the same equation bit for bit. u = 1 -
    e feeds back an output the FMU computes from u in the same frame: an algebraic loop."""
    program = blockc.compile_string(_diagram(
        lag, 'g = FMU("FMU_FILE", "model exchange", u = 1 - g.y, T = 0.05)\n'
             '  y = g.y\n  own = INT((1 - own - own) / 0.05)\n  log y, own'), "d.blk")
    r = program.run(0.3)
    np.testing.assert_array_equal(r["y"], r["own"])
    np.testing.assert_allclose(r["y"], (1 - np.exp(-2 * r.t / 0.05)) / 2, rtol=0, atol=1e-8)
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(_diagram(
            lag, 'g = FMU("FMU_FILE", "model exchange", u = 1 - 0.5 * e, T = 0.05)\n'
                 '  e = g.e'), "d.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message.startswith("algebraic loop: g.(inputs) -> g.e -> e -> g.(inputs)")
    assert_at(error, 4, 3, "d.blk")


def _bouncing(n: int, h: float, g: float = 9.81, e: float = 0.8, h0: float = 1.0,
              t_kick: float = 0.75, kick: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """The ball as blockc's semantics say, written here: between frame times the exact motion
    under gravity (which RK4 integrates exactly, up to rounding), at each frame time t_k an
    event if the height's sign changed since t_(k-1) (the bounce: h = 0, v = -e v) or the kick
    is due (v = v + kick), handled there."""
    H, V = np.empty(n), np.empty(n)
    x, v, kicked, above = h0, 0.0, False, h0 > 0
    for k in range(n):
        t = k * h
        if k > 0:
            x, v = x + v * h - 0.5 * g * h * h, v - g * h
            if (x > 0) != above or (not kicked and t >= t_kick):
                if x <= 0 and v < 0:
                    x, v = 0.0, -e * v
                if not kicked and t >= t_kick:
                    v, kicked = v + kick, True
            above = x > 0
        H[k], V[k] = x, v
    return H, V


def test_a_bounce_and_a_kick_are_handled_at_frame_boundaries(ball) -> None:
    program = blockc.compile_string(_diagram(ball, 'b = FMU("FMU_FILE")\n  h = b.h\n  v = b.v\n'
                                                   '  log h, v'), "d.blk")
    r = program.run(1.5)
    H, V = _bouncing(len(r), 1e-3)
    np.testing.assert_allclose(r["h"], H, rtol=0, atol=1e-11)
    np.testing.assert_allclose(r["v"], V, rtol=0, atol=1e-11)
    # the bounce: found at the first frame time after the ball reaches the floor
    first = math.sqrt(2 * 1.0 / 9.81)
    bounced = int(np.flatnonzero(np.diff(r["v"]) > 0)[0]) + 1
    assert 0 <= bounced * 1e-3 - first < 1e-3 and r["h"][bounced] == 0.0
    # the kick: due at 0.75 s, handled at frame 750 (its velocity up by 3 m/s from frame 749)
    assert r["v"][750] - r["v"][749] == pytest.approx(3.0 - 9.81e-3, abs=1e-12)


def test_an_fmus_wish_to_end_stops_the_run_and_keeps_the_log(ball, fmu_folders) -> None:
    program = blockc.compile_string(_diagram(ball, 'b = FMU("FMU_FILE", t_end = 0.2)\n'
                                                   '  h = b.h\n  log h'), "d.blk")
    with pytest.raises(blockc.SimulationError) as info:
        program.run(1.0)
    assert info.value.message == ("FMU 'b' asked to end the simulation at t = 0.2 s (frame "
                                  "200): the ball's time is up; the log up to t = 0.2 s is kept")
    assert_at(info.value, 4, 3, "d.blk")
    kept = info.value.result
    assert len(kept) == 201 and kept.t[-1] == 0.2
    np.testing.assert_allclose(kept["h"][:200], _bouncing(200, 1e-3)[0], rtol=0, atol=1e-12)
    assert fmu_folders() == []


def test_a_failed_evaluation_stops_the_run_with_the_fmus_message(lag) -> None:
    program = blockc.compile_string(_diagram(
        lag, 'u = sqrt(0.0505 - TIME())\n  g = FMU("FMU_FILE", "model exchange", u = u)\n'
             '  y = g.y\n  log u, y'), "d.blk")
    with pytest.raises(blockc.SimulationError) as info:
        program.run(0.2)
    # (sqrt of a negative number from the RK4 stage at 0.0505 s of frame 50)
    assert info.value.message == (
        "FMU 'g' failed in frame 50, between t = 0.05 s and 0.051 s: the input u is not a "
        "number; the log up to t = 0.05 s is kept")
    assert len(info.value.result) == 51


@pytest.mark.parametrize("interface", ["co-simulation", "model exchange"])
def test_the_diagram_chooses_the_interface_of_an_fmu_that_offers_both(lag, interface) -> None:
    program = blockc.compile_string(_diagram(
        lag, f'g = FMU("FMU_FILE", "{interface}", u = 1)\n  y = g.y\n  log y'), "d.blk")
    r = program.run(0.01)
    # co-simulation: one frame behind (y[1] is the step of frame 0), model exchange: the RK4
    # step of frame 0 is y[1] too, but not the exact exponential
    exact = 1 - math.exp(-1e-3 / 0.1)
    assert (r["y"][1] == exact) == (interface == "co-simulation")
    assert r["y"][1] == pytest.approx(exact, abs=1e-12)


@pytest.mark.parametrize(("second", "words"), [
    ('"model exchnage"', 'an FMU\'s interface is "co-simulation" or "model exchange", not '
                         '"model exchnage" (did you mean \'model exchange\'?)'),
])
def test_a_wrong_interface_is_a_located_error(lag, second, words) -> None:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(_diagram(lag, f'g = FMU("FMU_FILE", {second}, u = 1)\n  y = g.y'),
                              "d.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message == words
    line = _diagram(lag, f'g = FMU("FMU_FILE", {second}, u = 1)').splitlines()[3]
    assert_at(error, 4, line.index(second) + 1, "d.blk")


def test_co_simulation_asked_of_a_model_exchange_fmu_is_a_located_error(ball) -> None:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(_diagram(ball, 'b = FMU("FMU_FILE", "co-simulation")\n  h = b.h'),
                              "d.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message == "FMU 'ball' offers model exchange, not co-simulation"
    assert_at(error, 4, 11, "d.blk")


def test_a_model_exchange_fmu_in_a_systems_part_is_the_merged_systems(ball, tmp_path) -> None:
    """The plant with the ball, the controller watching its height over the bus: run part by
    part (each part its own compiled function), every logged number is the merged kernel's."""
    (tmp_path / "plant.blk").write_text(
        f'diagram plant\n  frame 1 ms\n  b = FMU("{ball}")\n'
        '  out = DAC(b.h, ch = 0, bits = 0)\nend\n')
    (tmp_path / "ctl.blk").write_text('diagram ctl\n  frame 1 ms\n  x = ADC(ch = 0, bits = 0)\n'
                                      '  log x\nend\n')
    runs = {}
    for parts in (True, False):
        program = blockc.compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk",
                                        parts=parts)
        assert (program.system is not None) == parts
        runs[parts] = program.run(1.0)
    np.testing.assert_array_equal(runs[True]["ctl.x"], runs[False]["ctl.x"])
    H, _ = _bouncing(1001, 1e-3)
    np.testing.assert_allclose(runs[True]["ctl.x"][1:], H[:-1], rtol=0, atol=1e-11)


@pytest.mark.parametrize("interface", ["co-simulation", "model exchange"])
def test_a_replicated_subsystem_with_an_fmu_gives_each_instance_its_own(lag, interface,
                                                                        tmp_path) -> None:
    """Three instances of a subsystem holding an FMU: three FMU instances, each with its own
    input (the loop is unrolled, and `blockc check` says why and lists them)."""
    from blockc.build.check import check

    path = tmp_path / "d.blk"
    path.write_text(
        f'subsystem lagged\n  input u\n  output y\n'
        f'  g = FMU("{lag}", "{interface}", u = u, T = 0.05)\n  y = g.y\nend\n\n'
        'diagram d\n  frame 1 ms\n  for k in 0..2\n    s[k] = lagged(u = k + 1)\n  end\n'
        '  y0 = s[0].y\n  y2 = s[2].y\n  log y0, y2\nend\n')
    r = blockc.compile_file(path).run(0.5)
    assert r["y0"][-1] == pytest.approx(1 - math.exp(-10), abs=1e-8)
    assert r["y2"][-1] == pytest.approx(3 * (1 - math.exp(-10)), abs=1e-8)
    said = check(path).summary()
    assert f"{path}:10:3: for k in 0..2: 3 instances, unrolled: each instance has an FMU of its " \
           "own" in said
    for k in range(3):
        assert (f"{path}:4:3: FMU s[{k}].g: 'lag', FMI {'2.0' if lag.stem == 'lag2' else '3.0'} "
                f"{interface}, 1 input, 2 outputs, 2 parameters") in said


def test_an_fmu_in_a_for_loops_body_is_a_located_error(lag) -> None:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(_diagram(lag, 'for k in 0..2\n    g[k] = FMU("FMU_FILE", u = k)\n'
                                            '  end'), "d.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message == ("an FMU is not replicated by a for loop directly: put it in a "
                             "subsystem and replicate that (each instance then has an FMU of its "
                             "own)")
    assert_at(error, 5, 12, "d.blk")


def test_check_lists_a_model_exchange_fmu_with_its_states(ball, tmp_path) -> None:
    from blockc.build.check import check

    path = tmp_path / "d.blk"
    path.write_text(_diagram(ball, 'b = FMU("FMU_FILE")\n  h = b.h'))
    version = "2.0" if ball.stem == "ball2" else "3.0"
    assert f"{path}:4:3: FMU b: 'ball', FMI {version} model exchange, 0 inputs, 2 outputs, " \
           "7 parameters, 2 continuous states" in check(path).summary()


def test_an_oscillator_of_two_states_is_integrated_as_the_diagrams_own(tmp_path) -> None:
    """The mass-spring-damper FMU in model exchange, its stiffness the diagram's: x and v are
    an INT pair's of the same equations bit for bit, and near the exact solution (the matrix
    exponential, the force's step at 0.1 s where it happens, not held over a frame)."""
    from scipy.linalg import expm

    osc = build("osc2", tmp_path)
    program = blockc.compile_string(_diagram(
        osc, 'f = STEP(at = 0.1 s, to = 2)\n'
             '  osc = FMU("FMU_FILE", "model exchange", f = f, k = 50)\n'
             '  x = osc.x\n  v = osc.v\n'
             '  xx = INT(vv, ic = 0.01)\n  vv = INT((f - 0.5 * vv - 50 * xx) / 1)\n'
             '  log f, x, v, xx, vv'), "d.blk")
    r = program.run(2.0, params={"osc.x0": 0.01})
    np.testing.assert_array_equal(r["x"], r["xx"])
    np.testing.assert_array_equal(r["v"], r["vv"])
    k, c = 50.0, 0.5
    system = np.array([[0.0, 1.0, 0.0], [-k, -c, 1.0], [0.0, 0.0, 0.0]])
    before = np.array([expm(system * t) @ [0.01, 0.0, 0.0] for t in r.t])
    at_step = expm(system * 0.1) @ [0.01, 0.0, 0.0]
    after = np.array([expm(system * (t - 0.1)) @ [at_step[0], at_step[1], 2.0] for t in r.t])
    exact = np.where((r.t < 0.1 - 1e-12)[:, None], before, after)
    np.testing.assert_allclose(r["x"], exact[:, 0], rtol=0, atol=2e-11)  # (RK4's: 5e-12)
    assert np.ptp(r["x"]) > 0.05


def test_model_exchange_runs_in_threads_have_their_own_instances(ball) -> None:
    """Four runs at once, each its own restitution: each is the run made alone (an instance
    shared by two threads would mix their states and events)."""
    from concurrent.futures import ThreadPoolExecutor

    program = blockc.compile_string(_diagram(ball, 'b = FMU("FMU_FILE")\n  h = b.h\n  log h'),
                                    "d.blk")
    values = [0.5, 0.6, 0.7, 0.9]
    alone = [program.run(1.5, params={"b.e": e}).data for e in values]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda e: program.run(1.5, params={"b.e": e}).data, values))
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(alone[0], alone[-1])


def test_a_model_exchange_run_in_stretches_is_the_run_in_one_call(ball, tmp_path) -> None:
    """A run whose log is written as it goes calls the kernel once per stretch: the FMU's
    states, event indicators and next time event carry across the calls (bounces and the kick
    fall inside stretches and on their boundaries)."""
    program = blockc.compile_string(_diagram(ball, 'b = FMU("FMU_FILE")\n  h = b.h\n  v = b.v\n'
                                                   '  log h, v'), "d.blk")
    whole = program.run(1.5)
    stretched = program.run(1.5, out=tmp_path / "b.npz", chunk_rows=50)
    assert stretched.rows == len(whole) == 1501
    with np.load(tmp_path / "b.npz") as z:
        for name in ("h", "v"):
            np.testing.assert_array_equal(z[name], whole[name], err_msg=name)


def _bouncing_ab2(n: int, h: float, g: float = 9.81, e: float = 0.8, h0: float = 1.0,
                  t_kick: float = 0.75, kick: float = 3.0) -> np.ndarray:
    """The ball under the two-step Adams-Bashforth method, written here: one Euler step at
    frame 0 and after each event that changed the states (the derivative before it is not
    the one after; an event that changes nothing, the height leaving the floor, keeps it)."""
    H = np.empty(n)
    x, v, kicked, above = h0, 0.0, False, h0 > 0
    dp = None  # (the derivative of the step before, when it may be used)
    for k in range(n):
        t = k * h
        if k > 0:
            if (x > 0) != above or (not kicked and t >= t_kick):
                if x <= 0 and v < 0:
                    x, v, dp = 0.0, -e * v, None
                if not kicked and t >= t_kick:
                    v, kicked, dp = v + kick, True, None
            above = x > 0
        H[k] = x
        d = (v, -g)
        if dp is None:
            x, v = x + h * d[0], v + h * d[1]
        else:
            x, v = x + h * (1.5 * d[0] - 0.5 * dp[0]), v + h * (1.5 * d[1] - 0.5 * dp[1])
        dp = d
    return H


def test_two_step_adams_bashforth_starts_again_after_an_event(ball) -> None:
    program = blockc.compile_string(_diagram(ball, 'b = FMU("FMU_FILE")\n  h = b.h\n  log h',
                                             method="ab2"), "d.blk")
    r = program.run(1.5)
    np.testing.assert_allclose(r["h"], _bouncing_ab2(len(r), 1e-3), rtol=0, atol=1e-12)


def test_an_fmu_inside_a_task_is_a_located_error(ball) -> None:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(_diagram(ball, 'every 10 frames\n    b = FMU("FMU_FILE")\n'
                                             '    h = b.h\n  end'), "d.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message.startswith("an FMU runs every frame and cannot be inside a task")
    assert_at(error, 5, 5, "d.blk")


def test_an_fmu_with_array_states_is_a_located_error(tmp_path) -> None:
    import zipfile

    built = build("ball3", tmp_path / "built")
    fmu = tmp_path / "arrays.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(fmu, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "modelDescription.xml":  # (h an array of one)
                data = data.replace(b'initial="calculated" unit="m"/>',
                                    b'initial="calculated" unit="m"><Dimension start="1"/>'
                                    b'</Float64>', 1)
            dst.writestr(name, data)
    text = f'diagram d\n  frame 1 ms\n  b = FMU("{fmu}")\n  v = b.v\nend\n'
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(text, "d.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message == ("FMU 'ball' has array states or event indicators (h): blockc "
                             "integrates scalar ones only")
    assert_at(error, 3, 11, "d.blk")
