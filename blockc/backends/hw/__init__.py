"""The hardware backend (docs/io.md): the frame format, the link and its transports (UDP, shared
memory), the kernel's side of the exchange and its pacing, channel maps, the real-time set-up,
the run's report and the run of a program on a link (the controller's side or the rig
emulator's).

    packet.py    the frame format (Python side)       exchange.py  the kernel's side, compiled
    link.py      an open link: the kernel's arrays    pacing.py    the frame clock, compiled
    behaviour.py how a link behaves                   channel_map.py  wiring and calibration
    udp.py, shm.py  the transports                    address.py   a link opened by address
    realtime.py  the thread's real-time set-up        session.py   a run on a link
    report.py    the run's report and histogram
"""

TRANSPORTS = ("udp", "shm")  # the hardware backend's transports, as `--backend` names them
