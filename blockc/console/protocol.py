"""What the console's page and its server say to each other over the websocket: JSON messages.

The server, on connect: `hello` (the diagram, its frame, its signals and parameters with their
display units, its events). Then, every `PERIOD` s: `status` (frame, time, running, the
run's state: waiting, running, paused, stopped, ended or faulted, with the fault's located
message), and `samples` for the page's scope (frames, and the values in display units, a
row per sample).

The page: `scope` (signals by name, a rate in Hz: a sample list of the live run, on the frame
event, every n-th frame), `set` (a parameter by name, a value in its display unit: staged, and
answered `set` with `ok` and, if refused, the check's message), `control` (pause, resume or
stop the run: answered `control` with `ok`, or why not). A message that is not JSON, not
an object, of an unknown type or with a bad field gets `error` with what was wrong; the
connection goes on.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from ..errors import BlockcError

__all__ = ["PERIOD", "Request", "parse"]

PERIOD = 0.05  # s between two messages of status and samples to a page


@dataclass(frozen=True)
class Request:
    type: str  # "scope" | "set"
    signals: tuple[str, ...] = ()
    rate: float = 50.0  # Hz
    name: str = ""
    value: float = math.nan
    action: str = ""  # (control) pause, resume, stop


def _field(message: dict[str, Any], key: str, kind: type, what: str) -> Any:
    value = message.get(key)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise BlockcError(f"'{message.get('type')}' needs '{key}': {what}")
    if isinstance(value, int) and not isinstance(value, bool) and kind is not str:
        try:
            float(value)
        except OverflowError:  # (JSON's integers have no bound; a float has)
            raise BlockcError(f"'{message.get('type')}' needs '{key}': {what}, got one too "
                              "large for a float") from None
    return value


def parse(text: str) -> Request:
    """The page's message, or a BlockcError saying what is wrong with it."""
    try:
        message = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise BlockcError("a message must be JSON") from None
    if not isinstance(message, dict):
        raise BlockcError("a message must be a JSON object with a 'type'")
    kind = message.get("type")
    if kind == "scope":
        signals = _field(message, "signals", list, "a list of signal names")
        if not all(isinstance(s, str) for s in signals):
            raise BlockcError("'scope' needs 'signals': a list of signal names")
        rate = float(_field(message, "rate", int | float, "samples per second, a number"))
        if not 0 < rate <= 1e6:
            raise BlockcError(f"'scope' needs a rate above 0 Hz, got {rate:g}")
        return Request("scope", tuple(signals), rate)
    if kind == "set":
        name = _field(message, "name", str, "a parameter's name")
        value = float(_field(message, "value", int | float, "a number"))
        return Request("set", name=name, value=value)
    if kind == "control":
        action = _field(message, "action", str, "pause, resume or stop")
        if action not in ("pause", "resume", "stop"):
            raise BlockcError(f"'control' needs 'action': pause, resume or stop, not {action!r}")
        return Request("control", action=action)
    raise BlockcError(f"unknown message type {kind!r}: 'scope', 'set' or 'control'")
