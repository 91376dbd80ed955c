"""Experiments (docs/scenarios.md): a scenario file in, runs on a backend out: the logs, the
summary table and the composite picture of the runs.

`load` reads and checks a scenario file; `run` runs it (`SimRuns` on the sim backend, threads;
`hardware.HardwareRuns` on the hardware backend, a rig per run); `summary` measures the runs
and draws them.
"""
