"""The sim backend's system (blockc/passes/merge.py): a plant and a controller, each its own
diagram, compiled into one run loop and wired by channel number with one frame of delay each
way."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blockc

PLANT = """diagram plant
    frame 1 ms
    method euler
    u = ADC(ch = 0, bits = 0)
    x = INT(u - x)
    n = NOISE(seed = 1)
    echo = DAC(ADC(ch = 5, bits = 0, range = 1e6), ch = 6, bits = 0, range = 1e6)
    y = DAC(x, ch = 1, bits = 0)
    log x, n, u
end
"""

CONTROLLER = """diagram ctl
    frame 1 ms
    param r = 1
    x = ADC(ch = 1, bits = 0)
    e = r - x
    i = DINT(2 * e)
    u = DAC(3 * e + i, ch = 0, bits = 0)
    k = FRAME()
    sent = DAC(k, ch = 5, bits = 0, range = 1e6)
    back = ADC(ch = 6, bits = 0, range = 1e6)
    log e, u, k, back
end
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("system")
    (d / "plant.blk").write_text(PLANT)
    (d / "ctl.blk").write_text(CONTROLLER)
    return d / "plant.blk", d / "ctl.blk"


@pytest.fixture(scope="module")
def system(files) -> blockc.Program:
    return blockc.compile_system(*files)


def test_a_channel_takes_one_frame_each_way(system) -> None:
    """The controller sends its frame number on AO5; the plant echoes AI5 to AO6; the
    controller reads it on AI6: two frames old, one per crossing of the bus."""
    r = system.run(0.05)
    k = r["ctl.k"]
    np.testing.assert_array_equal(r["ctl.back"][2:], k[:-2])
    assert np.all(r["ctl.back"][:2] == 0)
    assert sorted(r.outputs) == ["ctl.AO0", "ctl.AO5", "plant.AO1", "plant.AO6"]


def test_the_closed_loop_is_the_two_diagrams_with_the_delays(system) -> None:
    """Against the same loop written out by hand: forward Euler for the plant, the controller's
    forward-Euler DINT, and each signal crossing the bus a frame late."""
    r = system.run(1.0)
    h, n = 1e-3, len(r)
    x = np.zeros(n)
    u_plant = np.zeros(n)  # what the plant reads: the controller's u of the previous frame
    x_ctl = np.zeros(n)  # what the controller reads: the plant's x of the previous frame
    e, u, i = np.zeros(n), np.zeros(n), 0.0
    for k in range(n):
        e[k] = 1.0 - x_ctl[k]
        u[k] = 3 * e[k] + i
        i += h * 2 * e[k]
        if k + 1 < n:
            x[k + 1] = x[k] + h * (u_plant[k] - x[k])
            u_plant[k + 1] = u[k]
            x_ctl[k + 1] = x[k]
    np.testing.assert_allclose(r["plant.x"], x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["ctl.u"], u, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r["plant.u"], u_plant)
    assert 0.8 < r["plant.x"][-1] < 1.0  # and it is a working loop, on its way to the set point


def test_parameters_are_named_by_their_part(system, files) -> None:
    high = system.run(0.5, params={"ctl.r": 2.0})
    assert high["plant.x"][-1] > 1.5 * system.run(0.5)["plant.x"][-1]
    with pytest.raises(blockc.BlockcError, match=r"parameter 'r': a system's parameters are "
                       r"named by their part \('plant\.', 'ctl\.'\), as in 'plant\.r'"):
        blockc.compile_system(*files, r=2.0)
    with pytest.raises(blockc.BlockcError, match="unknown parameter 'ctl.rr'"):
        system.run(0.1, params={"ctl.rr": 1.0})


def test_a_part_draws_the_noise_it_draws_alone(system, files) -> None:
    alone = blockc.compile_file(files[0]).run(0.05)
    np.testing.assert_array_equal(system.run(0.05)["plant.n"], alone["n"])


def test_unconnected_inputs_of_a_part_and_bad_names(system) -> None:
    # AI5 of the plant is driven by the controller: an input given for it is overwritten after
    # frame 0; an input the other part does not drive stays
    r = system.run(0.005, inputs={"plant.AI7": 1.0})
    assert len(r) == 6
    with pytest.raises(blockc.BlockcError, match=r"input 'AI7': expected a part \(plant, ctl\)"):
        system.run(0.005, inputs={"AI7": 1.0})


def test_the_parts_must_agree_on_the_frame_and_the_method(tmp_path, files) -> None:
    slow = tmp_path / "slow.blk"
    slow.write_text(CONTROLLER.replace("frame 1 ms", "frame 2 ms"))
    with pytest.raises(blockc.BlockcError, match=r"one frame: plant .* 1000 us, ctl .* 2000 us"):
        blockc.compile_system(files[0], slow)
    rk4 = tmp_path / "rk4.blk"
    rk4.write_text(CONTROLLER.replace("    param r = 1\n", "    param r = 1\n    method rk4\n"
                                      "    z = INT(e)\n"))
    with pytest.raises(blockc.BlockcError, match="one integration method, got plant euler, "
                                                 "ctl rk4"):
        blockc.compile_system(files[0], rk4)


def test_a_disconnected_input_reads_nothing(files) -> None:
    """A wiring fault, simulated by the backend alone: ctl.AI6 unwired, the echo never arrives;
    the other channels still do."""
    cut = blockc.compile_system(*files, disconnected=("ctl.AI6",))
    r = cut.run(0.05)
    assert np.all(r["ctl.back"] == 0)
    assert r["plant.x"][-1] > 0  # the loop through AO0 and AI1 still runs
    with pytest.raises(blockc.BlockcError, match=r"disconnect 'ctl.AI9': no part reads that "
                       r"channel from another; connected inputs: plant.AI0, plant.AI5, "
                       r"ctl.AI1, ctl.AI6"):
        blockc.compile_system(*files, disconnected=("ctl.AI9",))
    with pytest.raises(blockc.BlockcError, match=r"expected a part \(plant, ctl\) and an input "
                                                 r"channel"):
        blockc.compile_system(*files, disconnected=("AI6",))


def test_an_instance_names_its_only_output_in_a_system(tmp_path, files) -> None:
    """As alone, `s` stands for the output of an instance with one output: `plant.s`."""
    plant = tmp_path / "sub_plant.blk"
    plant.write_text("""subsystem twice
    input u
    output y
    y = 2 * u
end
diagram sub_plant
    frame 1 ms
    s = twice(u = ADC(ch = 0, bits = 0))
    v = DAC(s, ch = 1, bits = 0)
    log s
end
""")
    system = blockc.compile_system(plant, files[1], log=["plant.s", "ctl.u"])
    r = system.run(0.01)
    assert r.names == ["plant.s", "ctl.u"]
    np.testing.assert_array_equal(r["plant.s"][1:], 2 * r["ctl.u"][:-1])
