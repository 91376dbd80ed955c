"""The hardware backend (docs/io.md): the frame format, the link and its transports (UDP, shared
memory), the kernel's side of the exchange and its pacing, channel maps, the real-time set-up,
the run's report and the rig emulator.
"""
