"""A diagram on the hardware backend runs as parts (backends/hw/parts_loop.py): a large one as one
part when it cannot be cut, in segments when it can; a small one as one part, the machine code
of it as a system's part. Against one scripted peer, each computes, logs
and sends what its one hardware kernel (`parts=False`) does, frame for frame: the inputs each
frame reads, the outputs held safe while the watchdog has tripped, the last datagram's safe
outputs flagged final."""

from __future__ import annotations

import socket
import threading

import numpy as np
import pytest

import blockc
from blockc.backends.hw import packet, udp
from blockc.backends.hw.behaviour import Behaviour
from blockc.codegen.part import SystemModule
from tests.backends.hw.test_udp import answer_hello
from tests.build.test_segments import _looped, chain

FRAMES = 30
SILENT = range(10, 17)  # the peer answers no command of these frames


def _scripted_peer(server: socket.socket, sent: list[packet.Packet]) -> None:
    """The unit: a sensor image for each frame's command (AI0 a ramp), but none in SILENT;
    keeps every command it receives, the last one (flagged final) too."""
    session, addr = answer_hello(server)
    seq = 1
    for k in range(FRAMES + 1):
        sent.append(packet.decode(server.recvfrom(2048)[0], kind=packet.COMMAND,
                                  session=session))
        if sent[-1].flags == packet.FINAL:  # (the run ended: at its last frame, or a fault)
            return
        if k < FRAMES and k not in SILENT:
            image = np.zeros(128)
            image[0] = 0.25 + 0.01 * k
            server.sendto(packet.encode(packet.SENSORS, session, seq, k, image), addr)
            seq += 1


def _against_the_peer(program: blockc.Program, **params
                      ) -> tuple[blockc.Result | blockc.SimulationError, list[packet.Packet]]:
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    sent: list[packet.Packet] = []
    peer = threading.Thread(target=_scripted_peer, args=(server, sent))
    peer.start()
    link = udp.connect(server.getsockname(), Behaviour(timeout=0.05, watchdog=3,
                                                        on_watchdog="continue"))
    try:
        r = program.run((FRAMES - 1) * 1e-3, link=link, params=params)
    except blockc.SimulationError as exc:  # (a fault: what it says, and its log)
        r = exc
    finally:
        link.close()
        peer.join(timeout=60)
        server.close()
    return r, sent


@pytest.mark.parametrize(("text", "blocks", "shape"), [(_looped(4), 5, "one part"),
                                                      (chain(6, "rk2"), 20, "segments"),
                                                      (_looped(4), None, "one part")],
                         ids=["one part", "segments", "small"])
def test_a_diagram_as_parts_on_the_hardware_backend_is_its_one_kernel(tmp_path, text, blocks,
                                                                      shape) -> None:
    path = tmp_path / "large.blk"
    path.write_text(text)
    parts = blockc.Program(path, hardware=True, segment_blocks=blocks)
    kernel = blockc.Program(path, hardware=True, parts=False)
    assert isinstance(parts.generated, SystemModule) and not isinstance(kernel.generated,
                                                                        SystemModule)
    assert (len(parts.generated.parts) == 1) == (shape == "one part")
    (a, sent_a), (b, sent_b) = _against_the_peer(parts), _against_the_peer(kernel)
    assert len(a) == len(b) == FRAMES and a.names == b.names
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert a.run_info.counts == b.run_info.counts
    assert a.run_info.counts["trips"] == 1 and a.run_info.counts["timeout"] == len(SILENT)
    assert [p.frame for p in sent_a] == [p.frame for p in sent_b]
    assert [p.flags for p in sent_a] == [p.flags for p in sent_b]
    assert sent_a[-1].flags == packet.FINAL
    for pa, pb in zip(sent_a, sent_b, strict=True):
        np.testing.assert_array_equal(pa.analog, pb.analog, err_msg=f"frame {pa.frame}")
    # the output channel (AO1): frame k waits for the image of frame k - 1, so frames 11..17
    # wait in vain; the third (13) trips the watchdog: the output is the safe 0 V until frame
    # 18 has input again, and in the last datagram
    out = np.array([p.analog[1] for p in sent_a])
    tripped, back = SILENT.start + 3, SILENT.stop + 1
    assert np.all(out[:tripped] != 0.0) and np.all(out[tripped:back] == 0.0)
    assert np.all(out[back:FRAMES] != 0.0) and out[FRAMES] == 0.0


def test_a_fault_in_a_part_on_the_hardware_backend_is_its_one_kernels(tmp_path) -> None:
    """A state that becomes non-finite in the last segment (the chain's `blow`): the frame's
    datagram still carries the outputs it computed, the next and last one the safe outputs,
    flagged final, and the fault is said with the log up to it, as by the one kernel."""
    path = tmp_path / "large.blk"
    path.write_text(chain(6, "rk2"))
    parts = blockc.Program(path, hardware=True, segment_blocks=20)
    kernel = blockc.Program(path, hardware=True, parts=False)
    assert len(parts.generated.parts) > 1
    (a, sent_a), (b, sent_b) = (_against_the_peer(p, blow=400) for p in (parts, kernel))
    assert isinstance(a, blockc.SimulationError) and str(a) == str(b)
    assert "became non-finite" in str(a) and 0 < len(a.result) == len(b.result) < FRAMES
    for name in a.result.names:
        np.testing.assert_array_equal(a.result[name], b.result[name], err_msg=name)
    assert [(p.frame, p.flags) for p in sent_a] == [(p.frame, p.flags) for p in sent_b]
    for pa, pb in zip(sent_a, sent_b, strict=True):
        np.testing.assert_array_equal(pa.analog, pb.analog, err_msg=f"frame {pa.frame}")
    assert sent_a[-1].flags == packet.FINAL and sent_a[-1].analog[1] == 0.0
    assert sent_a[-2].analog[1] != 0.0  # (the faulting frame's own outputs went out)


def test_a_controller_compiled_as_a_systems_part_runs_on_the_rig_without_a_compile(parts) -> None:
    """The controller is a system's second part (bus 1), but its code addresses its own bus
    only: on the hardware backend it is that part's text, so its machine code is loaded from
    the cache, not compiled again."""
    from blockc.blocks.io import IMAGE_SIZE
    from blockc.build.cache import is_compiled, write_generated

    plant, ctl = parts
    system = blockc.compile_system(plant, ctl)
    assert system.generated.labels == ["plant", "ctl"]
    ctl_part = system.generated.parts[1][1]
    assert is_compiled(write_generated(ctl_part.source))
    rig = blockc.Program(ctl, hardware=True)
    assert rig.generated.parts[0][1].source == ctl_part.source and not rig.system.cold_parts()
    # (while the system's IR keeps each I/O block's bus, for its links and channel names)
    buses = {n.name: n.statics["bus"] for n in system.ir.nodes
             if getattr(n.block, "io_kind", None)}
    assert buses["plant.u"] == 0 and buses["ctl.x"] == buses["ctl.u"] == 1
    assert ("ctl.AO0", IMAGE_SIZE) in system._driven and ("plant.AO1", 1) in system._driven
