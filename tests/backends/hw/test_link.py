"""The hardware backend beyond the lock-step basics of test_udp.py: shared memory, faults on the
wire (a damaging proxy, its books against the link's counts), channel maps on both ends, the
watchdog's policies, real-time pacing and overruns, and a stop by SIGINT mid-run. Real
processes and real sockets on loopback; every run is bounded in time."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import blockc
from blockc.backends.hw import packet, shm, udp
from blockc.backends.hw.behaviour import Behaviour
from blockc.backends.hw.report import read as _report
from tests.backends.hw.faulty_proxy import FaultyProxy
from tests.backends.hw.test_udp import _free_port, _rig, answer_hello, silent_unit
from tests.conftest import ROOT
from tests.passes.test_merge import CONTROLLER


def _blockc(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blockc", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_lock_step_over_shared_memory_is_the_sim_backend_bit_for_bit(parts, tmp_path) -> None:
    plant, ctl = parts
    name = f"test-{os.getpid()}-{time.monotonic_ns()}"
    rig = _rig(plant, f"shm:{name}", tmp_path / "rig.npz", "--duration", "0.5s",
               "--timeout", "2s")
    try:
        controller = blockc.Program(ctl, hardware=True)
        link = shm.open_link(name, Behaviour(timeout=2.0), hello_wait=120.0)
        assert link.transport == "shared memory"
        r = controller.run(0.5, link=link)
        link.close()
        _, err = rig.communicate(timeout=120)
    finally:
        rig.kill()
    assert rig.returncode == 0, err
    assert not shm.segment_path(name).exists()  # the rig removes its segment
    sim = blockc.compile_system(plant, ctl).run(0.5)
    for n in r.names:
        np.testing.assert_array_equal(r[n], sim[f"ctl.{n}"], err_msg=n)
    with np.load(tmp_path / "rig.npz") as plant_log:
        for n in ("x", "n", "u"):
            np.testing.assert_array_equal(plant_log[n], sim[f"plant.{n}"], err_msg=n)
    assert r.run_info.counts["accepted"] == 500 and r.run_info.counts["lost"] == 0


def test_faults_on_the_wire_are_counted_as_the_proxy_made_them(parts, tmp_path) -> None:
    """Drop, duplicate, corrupt, reorder and delay, each at 1% of the frames both ways, through
    a proxy between the controller and the rig: every fault is counted on the side it hit, by
    its kind, and the run completes every frame."""
    plant, ctl = parts
    port = _free_port()
    frames = 4001
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "4s", "--timeout", "10ms")
    rates = dict.fromkeys(("drop", "duplicate", "corrupt", "reorder", "delay"), 0.01)
    proxy = FaultyProxy(("127.0.0.1", port), rates, seed=7, window=(10, 2000), delay=20)
    proxy.start()
    try:
        controller = blockc.Program(ctl, hardware=True)
        link = udp.connect(("127.0.0.1", proxy.port), Behaviour(timeout=0.01),
                           hello_wait=120.0)
        r = controller.run((frames - 1) * 1e-3, link=link)
        link.close()
        _, err = rig.communicate(timeout=120)
    finally:
        rig.kill()
        proxy.close()
    assert rig.returncode == 0, err
    assert len(r) == frames
    for side, counts in (("to_controller", r.run_info.counts),
                         ("to_rig", _report(tmp_path / "rig.npz")["link"])):
        done = proxy.done[side]
        assert sum(done[f] for f in rates) >= 5, (side, done)  # the proxy did its work
        assert counts["checksum"] == done["corrupt"], (side, counts, done)
        assert counts["duplicate"] == done["duplicate"], (side, counts, done)
        assert counts["late"] == done["reorder"] + done["delay"], (side, counts, done)
        assert counts["lost"] == (done["drop"] + done["corrupt"] + done["reorder"]
                                  + done["delay"]), (side, counts, done)


def test_channel_maps_rewire_and_calibrate_both_ends(parts, tmp_path) -> None:
    """The controller's u leaves on the unit's AO3 at 2 V/V + 0.25 V and its x comes from AI4
    at 0.5 V/V; the rig's map undoes that on its side. The loop is the unmapped one."""
    plant, ctl = parts
    (tmp_path / "ctl_map.yaml").write_text(
        "unit: rig-b\noutputs:\n  AO0: {to: AO3, gain: 2, offset: 0.25}\n"
        "inputs:\n  AI1: {from: AI4, gain: 0.5}\n")
    (tmp_path / "rig_map.yaml").write_text(
        "inputs:\n  AI0: {from: AI3, gain: 0.5, offset: -0.125}\n"
        "outputs:\n  AO1: {to: AO4, gain: 2}\n")
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "0.3s", "--timeout", "2s",
               "--map", str(tmp_path / "rig_map.yaml"))
    try:
        out = _blockc("run", str(ctl), "--backend", "udp", "--connect", f"127.0.0.1:{port}",
                      "--duration", "0.3s", "--timeout", "2s", "--map",
                      str(tmp_path / "ctl_map.yaml"), "--out", str(tmp_path / "ctl.npz"))
        _, err = rig.communicate(timeout=120)
    finally:
        rig.kill()
    assert out.returncode == 0 and rig.returncode == 0, out.stderr + err
    sim = blockc.compile_system(plant, ctl).run(0.3)
    with np.load(tmp_path / "ctl.npz") as c, np.load(tmp_path / "rig.npz") as p:
        np.testing.assert_allclose(c["u"], sim["ctl.u"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(p["x"], sim["plant.x"], rtol=1e-12, atol=1e-12)
        assert np.ptp(p["x"]) > 0.1  # (the loop moved)
    bad = tmp_path / "bad_map.yaml"
    bad.write_text("outputs:\n  AO0: {to: AI3}\n")
    res = _blockc("run", str(ctl), "--backend", "udp", "--connect", "127.0.0.1:9",
                  "--map", str(bad))
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert f"{bad}:2:" in res.stderr and "must be AOn" in res.stderr


class _FakeController:
    """A controller by hand: says hello to a rig, sends `frames` commands with AO0 = 1 V at
    once, then goes silent; keeps what the rig sends."""

    def __init__(self, port: int, frames: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(("127.0.0.1", port))
        self.sock.settimeout(0.2)
        self.session = 12345
        self.frames, self.received = frames, []

    def run(self) -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # the rig may still be compiling
            try:
                self.sock.send(packet.encode(udp.HELLO, self.session, 0, 0, np.zeros(128)))
                self.sock.recv(2048)
                break
            except (TimeoutError, ConnectionRefusedError):
                time.sleep(0.1)
        command = np.zeros(128)
        command[0] = 1.0
        for k in range(self.frames):  # all at once: the rig takes one per frame, in order
            self.sock.send(packet.encode(packet.COMMAND, self.session, k + 1, k, command))
        self.sock.settimeout(0.5)
        try:
            while True:
                self.received.append(packet.decode(self.sock.recv(2048), kind=packet.SENSORS,
                                                   session=self.session))
        except TimeoutError:
            pass


def test_the_rig_holds_safe_plant_inputs_while_the_controller_is_silent(parts, tmp_path):
    plant, _ = parts
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "0.03s", "--timeout", "50ms",
               "--watchdog", "3")
    fake = _FakeController(port, 10)
    fake.run()
    _, err = rig.communicate(timeout=120)
    fake.sock.close()
    assert rig.returncode == 0, err  # the rig's default policy: continue
    with np.load(tmp_path / "rig.npz") as log:
        u, n = log["u"], len(log["u"])
    report = _report(tmp_path / "rig.npz")
    assert n == 31 and report["link"]["trips"] == 1
    assert report["link"]["timeout"] == 31 - 11  # frames 11..30 waited in vain
    # frames 1..10 have the commands, 11 and 12 hold the last one, the trip at 13 makes them 0
    np.testing.assert_array_equal(u[1:13], 1.0)
    np.testing.assert_array_equal(u[13:], 0.0)
    # the rig's sensor outputs are at their safe value (0 V) from the trip on
    late = [p for p in fake.received if p.frame >= 13]
    assert late and all(p.analog[1] == 0.0 for p in late)


def test_a_controller_that_continues_holds_its_outputs_safe_until_input_returns(parts):
    _, ctl = parts
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    sent: list[packet.Packet] = []

    def peer() -> None:  # answers frames 0..4, is silent for 6 frames, answers again
        session, addr = answer_hello(server)
        image = np.zeros(128)
        image[1] = 0.5
        seq = 1
        for k in range(20):
            sent.append(packet.decode(server.recvfrom(2048)[0], kind=packet.COMMAND,
                                      session=session))
            if not 5 <= k < 11:
                server.sendto(packet.encode(packet.SENSORS, session, seq, k, image), addr)
                seq += 1

    t = threading.Thread(target=peer)
    t.start()
    link = udp.connect(server.getsockname(), Behaviour(timeout=0.05, watchdog=3,
                                                        on_watchdog="continue"))
    r = blockc.Program(ctl, hardware=True).run(0.019, link=link)
    t.join()
    server.close()
    link.close()
    c = r.run_info.counts
    assert len(r) == 20 and c["trips"] == 1 and c["timeout"] == 6
    u_sent = np.array([p.analog[0] for p in sent])
    # frames 6..11 wait in vain; the third (frame 8) trips: its output and those after it
    # are the safe 0 V until frame 12 has input again
    np.testing.assert_array_equal(u_sent[8:12], 0.0)
    assert np.all(u_sent[:8] != 0.0) and np.all(u_sent[12:] != 0.0)


def test_real_time_runs_are_paced_and_reported(parts, tmp_path) -> None:
    """Both ends at their frame over UDP, free running: the run takes its real time, and the
    report (in the log file and the PNG) has what the frames did."""
    plant, ctl = parts
    port = _free_port()
    # each end starts its clock when it is ready; the controller's last datagram ends the rig
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "60s", "--realtime",
               "--priority", "0")
    try:
        t0 = time.perf_counter()
        out = _blockc("run", str(ctl), "--backend", "udp", "--connect", f"127.0.0.1:{port}",
                      "--duration", "0.5s", "--realtime", "--out", str(tmp_path / "ctl.npz"))
        _, err = rig.communicate(timeout=120)
    finally:
        rig.kill()
    assert out.returncode == 0, out.stderr
    assert rig.returncode == 0, err
    report = _report(tmp_path / "ctl.npz")
    assert report["mode"] == "real time, free running" and report["frames"] == 501
    assert _report(tmp_path / "rig.npz")["peer_ended_at"] is not None
    # paced: 501 frames of 1 ms (and any skipped ticks) take their time; unpaced they take ~20 ms
    wall = report["wall_s"]
    assert wall >= 0.5 + 1e-3 * report["skipped_ticks"] - 0.01 and wall < time.perf_counter() - t0
    assert report["skipped_ticks"] >= report["overruns"] >= 0
    assert report["link"]["accepted"] > 100
    for key in ("p50", "p99", "p99.9", "max"):
        assert report["lateness_us"][key] >= 0 and report["compute_us"][key] > 0
    assert report["lateness_us"]["p50"] <= report["lateness_us"]["p99"] \
        <= report["lateness_us"]["max"]
    assert "overruns" in out.stdout and "lateness" in out.stdout
    assert (tmp_path / "ctl_timing.png").stat().st_size > 10_000
    with np.load(tmp_path / "ctl.npz") as data:
        assert data["rt:lateness_ns"].shape == (501,)


FAST = CONTROLLER.replace("frame 1 ms", "frame 1 us")  # no frame can keep to 1 us with I/O


def test_an_overrun_skips_ticks_or_stops_the_run_by_policy(tmp_path) -> None:
    (tmp_path / "fast.blk").write_text(FAST)
    program = blockc.Program(tmp_path / "fast.blk", hardware=True)
    server, t = silent_unit()
    link = udp.connect(server.getsockname(), Behaviour(realtime=True))
    r = program.run(0.002, link=link)
    link.close()
    t.join()
    assert len(r) == 2001 and r.run_info.counts["overruns"] > 0
    assert r.run_info.counts["skipped"] >= r.run_info.counts["overruns"]
    server.close()
    server, t = silent_unit()
    link = udp.connect(server.getsockname(), Behaviour(realtime=True, on_overrun="stop"))
    with pytest.raises(blockc.SimulationError, match=r"an overrun stopped the run at t = "
                       r"[0-9.e-]+ s \(frame \d+\): frame \d+ was still running at this "
                       r"frame's tick \(overrun policy: stop\)") as info:
        program.run(0.002, link=link)
    link.close()
    t.join()
    server.close()
    assert info.value.result.run_info.counts["overruns"] == 1


@pytest.mark.parametrize(("stopped", "sig", "code"), [("controller", signal.SIGINT, 130),
                                                   ("rig", signal.SIGTERM, 143)])
def test_a_signal_mid_run_sends_safe_outputs_and_keeps_the_whole_log(parts, tmp_path, stopped,
                                                                     sig, code) -> None:
    """Ctrl-C to the controller (or SIGTERM to the rig) in a long lock-step run: it stops at a
    frame boundary, sends its safe outputs, writes its log up to the stop and the report, and
    exits 128 + the signal. Its last datagram, flagged final, ends the other side's run, one
    frame later, its log kept too. Both logs are the sim backend's, row for row. The timeouts
    are long: a shared machine can stall a process for tens of ms, and a timed-out frame holds
    its input, which is the watchdog's business (tested above), not lock-step's."""
    plant, ctl = parts
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "600s", "--timeout", "2s")
    controller = subprocess.Popen(
        [sys.executable, "-m", "blockc", "run", str(ctl), "--backend", "udp", "--connect",
         f"127.0.0.1:{port}", "--duration", "600s", "--timeout", "2s",
         "--out", str(tmp_path / "ctl.npz")],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # the controller says when it runs; then both run for a while
        assert "running on UDP" in controller.stdout.readline()
        time.sleep(3.0)
        (controller if stopped == "controller" else rig).send_signal(sig)
        out, cerr = controller.communicate(timeout=60)
        _, rerr = rig.communicate(timeout=60)
    finally:
        controller.kill()
        rig.kill()
    assert "Traceback" not in cerr + rerr
    codes = {"controller": controller.returncode, "rig": rig.returncode}
    other = "rig" if stopped == "controller" else "controller"
    assert codes[stopped] == code and codes[other] == 0, (codes, cerr, rerr)
    reports = {"controller": _report(tmp_path / "ctl.npz"), "rig": _report(tmp_path / "rig.npz")}
    assert reports[stopped]["stopped"] == signal.Signals(sig).name
    n = reports[stopped]["frames"]
    assert n > 1000
    for side in reports.values():  # every frame had its peer's datagram in time
        assert side["link"]["timeout"] == 0, reports
    # the other side ran frame n on the stopped one's frame n - 1; the final datagram ended it
    assert reports[other]["peer_ended_at"] == reports[other]["frames"] == n + 1
    if stopped == "controller":
        assert "stopped by SIGINT" in out + cerr
    with np.load(tmp_path / "ctl.npz") as c, np.load(tmp_path / "rig.npz") as p:
        rows = min(len(c["t"]), len(p["t"]))
        assert {len(c["t"]), len(p["t"])} == {n, n + 1}
        np.testing.assert_array_equal(c["t"], np.arange(len(c["t"])) * 1e-3)
        sim = blockc.compile_system(plant, ctl).run((rows - 1) * 1e-3)
        for name in ("e", "u", "k", "back"):
            np.testing.assert_array_equal(c[name][:rows], sim[f"ctl.{name}"], err_msg=name)
        np.testing.assert_array_equal(p["x"][:rows], sim["plant.x"])


@pytest.mark.parametrize(("args", "message"), [
    (["--priority", "500"], "the SCHED_FIFO priority is 1..99 (or 0: normal scheduling), got 500"),
    (["--cpu", "4096"], "CPU 4096 is not one this process may use"),
    (["--histogram", "timing.txt"], "--histogram must name a .png file, got 'timing.txt'"),
    (["--watchdog", "-1"], "the watchdog counts frames: a whole number >= 0, got -1"),
    (["--timeout", "0s"], "--timeout"),
    (["--spin", "3 kg"], "--spin"),
    (["--connect", "no.such.host.invalid:5555"], "cannot resolve the host 'no.such.host.invalid'"),
    (["--connect", "5555"], "--connect expects HOST:PORT"),
    (["--backend", "shm", "--connect", "a/b"], "shm:NAME takes a name of letters"),
])
def test_bad_link_options_are_one_clear_message_before_anything_runs(parts, args, message):
    _, ctl = parts
    base = ["run", str(ctl), "--backend", "udp", "--connect", "127.0.0.1:9", "--realtime"]
    if "--connect" in args or "--backend" in args:
        base = ["run", str(ctl), "--realtime", *([] if "--backend" in args else
                                                  ["--backend", "udp"])]
    res = _blockc(*base, *args, timeout=120)
    assert res.returncode == 1, res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_where_real_time_is_not_permitted_the_run_says_so_and_goes_on(monkeypatch) -> None:
    """The fall-back path of the set-up (as root here everything is granted): SCHED_FIFO and
    mlockall refused, the run at normal priority, with the reason in the report's set-up."""
    from blockc.backends.hw import realtime

    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(realtime.os, "sched_setscheduler", refuse)
    monkeypatch.setattr(realtime, "_libc", _RefusingLibc(realtime._libc))
    notes = []
    priority = realtime.Priority(fifo=80)
    outcome = realtime.run_linked(lambda: notes.append("ran") or "result", _NoLink(),
                                  priority, realtime.lock_memory(priority))
    assert outcome.result == "result" and notes == ["ran"] and outcome.error is None
    text = "; ".join(outcome.setup)
    assert "SCHED_FIFO 80 not permitted (Operation not permitted: it needs CAP_SYS_NICE or an " \
           "rtprio limit): running at normal priority" in text
    assert "memory not locked" in text


class _RefusingLibc:
    def __init__(self, libc) -> None:
        self._libc = libc

    def mlockall(self, _flags) -> int:
        import ctypes

        ctypes.set_errno(1)
        return -1

    def __getattr__(self, name):
        return getattr(self._libc, name)


class _NoLink:
    def stop(self) -> None:
        pass
