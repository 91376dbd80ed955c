"""The hardware backend over UDP on loopback (blockc/udp.py, blockc/runtime/hw.py): the
controller in this process, the rig emulator (`blockc rig`) serving the plant in another, one
datagram each way per frame, lock-step. The logs are those of the sim backend's system, bit for
bit (tests/passes/test_merge.py has the same two diagrams)."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading

import numpy as np
import pytest

import blockc
from blockc.backends.hw import packet, udp
from blockc.backends.hw.behaviour import Behaviour
from tests.conftest import ROOT


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def answer_hello(server: socket.socket) -> tuple[int, tuple[str, int]]:
    """Be the unit for the controller's hello on `server`: answer it. Its session and address."""
    data, peer = server.recvfrom(2048)
    session = int.from_bytes(data[8:12], "little")
    server.sendto(packet.encode(udp.HELLO, session, 1, 0, np.zeros(128)), peer)
    return session, peer


def silent_unit() -> tuple[socket.socket, threading.Thread]:
    """A unit on loopback that answers the hello (in a thread, joined by the caller) and then
    only listens."""
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    t = threading.Thread(target=answer_hello, args=(server,))
    t.start()
    return server, t


def _rig(plant, where: int | str, out, *extra: str) -> subprocess.Popen:
    """`blockc rig` in its own process, on a UDP port of loopback or an address (shm:NAME)."""
    address = f"127.0.0.1:{where}" if isinstance(where, int) else where
    return subprocess.Popen(
        [sys.executable, "-m", "blockc", "rig", str(plant), "--listen", address,
         "--out", str(out), "--quiet", *extra],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_lock_step_over_udp_is_the_sim_backend_bit_for_bit(parts, tmp_path) -> None:
    plant, ctl = parts
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "0.5s", "--timeout", "2s")
    try:
        controller = blockc.Program(ctl, hardware=True)
        link = udp.connect(("127.0.0.1", port), Behaviour(timeout=2.0), hello_wait=120.0)
        r = controller.run(0.5, link=link)
        link.close()
        _, err = rig.communicate(timeout=120)
    finally:
        rig.kill()
    assert rig.returncode == 0, err
    plant_log = np.load(tmp_path / "rig.npz")
    sim = blockc.compile_system(plant, ctl).run(0.5)
    for name in r.names:
        np.testing.assert_array_equal(r[name], sim[f"ctl.{name}"], err_msg=name)
    for name in ("x", "n", "u"):
        np.testing.assert_array_equal(plant_log[name], sim[f"plant.{name}"], err_msg=name)
    assert r.run_info.counts["accepted"] == len(r) - 1 == 500  # (frame 0 has no input yet)
    assert r.run_info.counts["timeout"] == 0 and r.run_info.counts["lost"] == 0
    np.testing.assert_array_equal(r["back"][2:], r["k"][:-2])  # the round trip: two frames


def test_a_silent_peer_trips_the_watchdog_and_the_outputs_go_safe(parts) -> None:
    """A rig that never answers after the hello: each frame waits its timeout, and after 5
    frames without input the run stops, outputs at their safe values, the log kept."""
    _, ctl = parts
    server, t = silent_unit()
    port = server.getsockname()[1]
    controller = blockc.Program(ctl, hardware=True)
    link = udp.connect(("127.0.0.1", port), Behaviour(timeout=0.01, watchdog=5))
    with pytest.raises(blockc.SimulationError, match="I/O watchdog stopped the run at t = "
                       r"0.005 s \(frame 5\): no input from the peer for 5 frames; the "
                       "outputs were set to their safe values, the log up to frame 4 is kept"
                       ) as info:
        controller.run(1.0, link=link)
    t.join()
    server.close()
    link.close()
    res = info.value.result
    assert len(res) == 5 and res.run_info.counts["timeout"] == 5
    assert res.outputs["AO0"] == 0.0  # u's safe value (the DAC's default, 0)


def test_a_program_without_a_hardware_kernel_refuses_a_link(parts) -> None:
    _, ctl = parts
    with pytest.raises(blockc.BlockcError, match="needs a hardware kernel"):
        blockc.Program(ctl).run(0.01, link=object())


def test_bad_packets_are_counted_and_never_stop_the_run(parts) -> None:
    """A peer (a thread here) that answers every frame, and before each answer sends the
    kernel a damaged copy, one of another session, a short one, a good copy from another
    address and the previous answer again:
    the kernel counts each by its reason and runs all its frames."""
    _, ctl = parts
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    port = server.getsockname()[1]
    frames = 50
    image = np.zeros(128)
    image[1] = 0.25  # AI1: what the controller reads as x

    def peer() -> None:
        session, addr = answer_hello(server)
        previous = None
        for k in range(frames):
            server.recvfrom(2048)  # the controller's command for frame k
            good = packet.encode(packet.SENSORS, session, k + 1, k, image)
            damaged = bytearray(good)
            damaged[300] ^= 0xFF
            server.sendto(bytes(damaged), addr)
            server.sendto(packet.encode(packet.SENSORS, session + 1, k + 1, k, image), addr)
            server.sendto(good[:100], addr)
            stranger.sendto(good, addr)  # a good packet, from the wrong address
            if previous is not None:
                server.sendto(previous, addr)
            server.sendto(good, addr)
            previous = good

    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t = threading.Thread(target=peer)
    t.start()
    controller = blockc.Program(ctl, hardware=True)
    link = udp.connect(("127.0.0.1", port), Behaviour(timeout=2.0))
    r = controller.run((frames - 1) * 1e-3, link=link)
    t.join()
    server.close()
    link.close()
    c = r.run_info.counts
    # frame k + 1 takes the peer's answer to frame k: the last answer is not read
    assert c["accepted"] == frames - 1 and len(r) == frames
    assert c["checksum"] == c["session"] == c["size"] == c["source"] == frames - 1
    stranger.close()
    assert c["duplicate"] == frames - 2 and c["timeout"] == 0 and c["lost"] == 0
    assert np.all(r["e"][1:] == 1 - 0.25)  # the good packets' AI1, from frame 1 on


def test_the_command_line_retargets_the_controller(parts, tmp_path) -> None:
    """`blockc rig PLANT --listen ...` and `blockc run CTL --backend udp --connect ...`: the
    same controller file, only the backend changes."""
    plant, ctl = parts
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "0.2s", "--timeout", "2s")
    try:
        out = subprocess.run(
            [sys.executable, "-m", "blockc", "run", str(ctl), "--backend", "udp", "--connect",
             f"127.0.0.1:{port}", "--duration", "0.2s", "--timeout", "2s",
             "--out", str(tmp_path / "ctl.npz")],
            cwd=ROOT, capture_output=True, text=True, timeout=300)
        rig.communicate(timeout=120)
    finally:
        rig.kill()
    assert out.returncode == 0, out.stderr
    assert (f"ctl: 201 frames of 1000 us over UDP with 127.0.0.1:{port}, lock-step"
            in out.stdout)
    assert "link: 200 inputs accepted\n" in out.stdout
    sim = blockc.compile_system(plant, ctl).run(0.2)
    np.testing.assert_array_equal(np.load(tmp_path / "ctl.npz")["u"], sim["ctl.u"])
    np.testing.assert_array_equal(np.load(tmp_path / "rig.npz")["x"], sim["plant.x"])
    bad = subprocess.run([sys.executable, "-m", "blockc", "run", str(ctl), "--backend", "udp"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1
    assert "--backend udp needs --connect HOST:PORT" in bad.stderr


@pytest.mark.parametrize("transport", ["udp", "shm"])
def test_waiting_for_a_unit_is_said_at_once_and_counted_down(transport) -> None:
    """No unit at the address: `waiting` hears the seconds left at once and about once a second
    after, then the wait ends in the located refusal, not in silence."""
    import io

    from blockc.backends.hw.address import open_at
    from blockc.cli.progress import PeerWait

    address = f"127.0.0.1:{_free_port()}" if transport == "udp" else "shm:nobody-here"
    told: list[float] = []
    with pytest.raises(blockc.BlockcError, match="no I/O unit answers .*waited 2.5 s"):
        open_at(address, Behaviour(), listen=False, what="--connect", hello_wait=2.5,
                waiting=told.append)
    assert 2.4 < told[0] <= 2.5 and len(told) == 3, told  # 2.5, 1.5, 0.5 s left
    assert all(0.9 < a - b < 1.2 for a, b in zip(told, told[1:], strict=False)), told
    stream = io.StringIO()
    shown = PeerWait(f"the I/O unit at {address}", stream)
    for left in told:
        shown(left)
    assert stream.getvalue() == (f"waiting for the I/O unit at {address} (up to 2 s); start it, "
                                 "or Ctrl-C\n")  # not a terminal: the next line in 15 s
