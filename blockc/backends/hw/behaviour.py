"""How a link behaves beyond carrying datagrams (docs/io.md): lock-step or real time, the
watchdog and the overrun policies, the channel map. Plain data, checked when made: the command
line builds one from its options before anything compiles or connects."""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import BlockcError
from .channel_map import ChannelMap

__all__ = ["DEFAULT", "Behaviour", "OVERRUN_POLICIES", "WATCHDOG_POLICIES"]

WATCHDOG_POLICIES = ("stop", "continue")
OVERRUN_POLICIES = ("skip", "stop")


@dataclass(frozen=True)
class Behaviour:
    """What a link does, beyond carrying datagrams."""

    timeout: float = 0.1  # s: the longest wait for one frame's input in lock-step
    watchdog: int = 0  # frames in a row without new input that trip the watchdog (0: never)
    on_watchdog: str = "stop"  # or "continue": outputs held safe until the input returns
    safe_inputs: bool = False  # a trip also sets the inputs to their safe values (the rig)
    realtime: bool = False  # paced at the frame and free running; else lock-step, unpaced
    on_overrun: str = "skip"  # or "stop"
    spin: float = 20e-6  # s spun before each deadline
    channel_map: ChannelMap | None = None

    def __post_init__(self) -> None:
        if self.on_watchdog not in WATCHDOG_POLICIES:
            raise BlockcError(f"the watchdog policy is one of {', '.join(WATCHDOG_POLICIES)}, "
                              f"got '{self.on_watchdog}'")
        if self.on_overrun not in OVERRUN_POLICIES:
            raise BlockcError(f"the overrun policy is one of {', '.join(OVERRUN_POLICIES)}, "
                              f"got '{self.on_overrun}'")
        if isinstance(self.watchdog, bool) or not isinstance(self.watchdog, int) \
                or self.watchdog < 0:
            raise BlockcError(f"the watchdog counts frames: a whole number >= 0, got "
                              f"{self.watchdog!r}")
        if not self.timeout > 0:
            raise BlockcError(f"the link's timeout must be more than 0 s, got {self.timeout}")


DEFAULT = Behaviour()
