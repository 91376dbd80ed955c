"""Experiments (docs/scenarios.md): a scenario file in, runs on a backend out: the logs, the
summary table and the composite picture of the runs.
"""
