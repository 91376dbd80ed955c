"""The operator's console (issue 18): a web page to watch and steer a live run, served on
loopback, one more client of the run's live interface (backends/live.py)."""

from .server import ConsoleServer

__all__ = ["ConsoleServer"]
