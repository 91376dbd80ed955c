"""What a program is compiled from: a diagram file, diagram text, or a system of parts.

A system is the sim backend's plant and controller in one run loop (blockc/passes/merge.py): its
parameters are named by part (`plant.throttle_deg`, `ctl.kp`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..errors import BlockcError
from ..ir.names import split_part
from ..units import Quantity

__all__ = ["Source", "SystemSource", "digest", "file_digest", "identity", "split_overrides"]


@dataclass(frozen=True)
class SystemSource:
    """What a system is compiled from: its parts, in bus order, as (prefix, diagram file)."""

    parts: tuple[tuple[str, Path], ...]
    # inputs left unconnected, as "ctl.AI2": a wiring fault, simulated by the backend alone
    disconnected: tuple[str, ...] = ()

    def describe(self) -> str:
        return " + ".join(f"{prefix}={path}" for prefix, path in self.parts)


# a diagram file, diagram text as (text, name), or a system
Source = Path | tuple[str, str] | SystemSource


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_digest(path: str | Path) -> str | None:
    try:
        return digest(Path(path).read_bytes())
    except OSError:
        return None


def identity(source: Source) -> tuple[str, str] | None:
    """(where it is, the digest of its text) for a cache key; None if a file cannot be read
    (the compile then reports it)."""
    if isinstance(source, SystemSource):
        tops = [file_digest(path) for _, path in source.parts]
        if None in tops:
            return None
        return (repr(([(p, str(f.resolve())) for p, f in source.parts], source.disconnected)),
                repr(tops))
    if isinstance(source, Path):
        top = file_digest(source)
        return None if top is None else (str(source.resolve()), top)
    return source[1], digest(source[0].encode("utf-8"))


def split_overrides(source: SystemSource, overrides: Mapping[str, Quantity]
                    ) -> dict[str, dict[str, Quantity]]:
    """`plant.throttle_deg` -> the plant's `throttle_deg`; a name without a part is an error."""
    out: dict[str, dict[str, Quantity]] = {prefix: {} for prefix, _ in source.parts}
    for name, q in overrides.items():
        prefix, rest = split_part(name)
        if prefix not in out or not rest:
            parts = ", ".join(f"'{p}.'" for p in out)
            raise BlockcError(f"parameter '{name}': a system's parameters are named by their "
                              f"part ({parts}), as in '{next(iter(out))}.{name}'")
        out[prefix][rest] = q
    return out
