"""Physical units: every literal with a unit is converted to SI once, at compile time.

A dimension is a vector of exponents over (m, kg, s, A, K, rad). The angle is a base dimension of
its own so that `2000 rpm` (an angular speed) is not silently accepted where a frequency in Hz is
expected: 1 Hz is one cycle per second, 1 rpm is 2*pi/60 rad/s. A plain number has no dimension
recorded ("unspecified") and is accepted anywhere, in SI.

Compound units are written without spaces: `9.81 m/s^2`, `0.14 kg*m^2`, `43.5 MJ/kg`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .errors import BlockcError, clip, did_you_mean

__all__ = ["Dim", "Quantity", "parse_unit", "parse_quantity", "quantity", "seconds", "UnitError",
           "TIME", "FREQUENCY", "DIMENSIONLESS", "ANGLE", "si_unit", "display_unit", "unit_factor"]

_BASES = ("m", "kg", "s", "A", "K", "rad")


@dataclass(frozen=True)
class Dim:
    exps: tuple[int, ...] = (0, 0, 0, 0, 0, 0)

    def __mul__(self, other: Dim) -> Dim:
        return Dim(tuple(a + b for a, b in zip(self.exps, other.exps, strict=True)))

    def __truediv__(self, other: Dim) -> Dim:
        return Dim(tuple(a - b for a, b in zip(self.exps, other.exps, strict=True)))

    def __pow__(self, n: int) -> Dim:
        return Dim(tuple(a * n for a in self.exps))

    @property
    def is_dimensionless(self) -> bool:
        return not any(self.exps)

    def __str__(self) -> str:
        name = _DIM_NAMES.get(self.exps)
        if name:
            return name
        pairs = list(zip(_BASES, self.exps, strict=True))
        num = [f"{b}^{e}" if e != 1 else b for b, e in pairs if e > 0]
        den = [f"{b}^{-e}" if e != -1 else b for b, e in pairs if e < 0]
        text = "*".join(num) or "1"
        return text + "".join(f"/{d}" for d in den)  # m^2/s^2/K, as units are written


def _d(m=0, kg=0, s=0, A=0, K=0, rad=0) -> Dim:
    return Dim((m, kg, s, A, K, rad))


DIMENSIONLESS = _d()
TIME = _d(s=1)
FREQUENCY = _d(s=-1)
LENGTH = _d(m=1)
MASS = _d(kg=1)
ANGLE = _d(rad=1)
FORCE = _d(m=1, kg=1, s=-2)
PRESSURE = _d(m=-1, kg=1, s=-2)
ENERGY = _d(m=2, kg=1, s=-2)
POWER = _d(m=2, kg=1, s=-3)
VOLTAGE = _d(m=2, kg=1, s=-3, A=-1)
CURRENT = _d(A=1)
VOLUME = _d(m=3)
TEMPERATURE = _d(K=1)
ANGULAR_SPEED = _d(rad=1, s=-1)

_DIM_NAMES = {
    DIMENSIONLESS.exps: "dimensionless",
    TIME.exps: "time",
    FREQUENCY.exps: "frequency",
    LENGTH.exps: "length",
    MASS.exps: "mass",
    ANGLE.exps: "angle",
    FORCE.exps: "force",
    PRESSURE.exps: "pressure",
    ENERGY.exps: "energy (or torque)",
    POWER.exps: "power",
    VOLTAGE.exps: "voltage",
    CURRENT.exps: "current",
    VOLUME.exps: "volume",
    TEMPERATURE.exps: "temperature",
    ANGULAR_SPEED.exps: "angular speed",
    _d(m=1, s=-1).exps: "speed",
    _d(m=1, s=-2).exps: "acceleration",
    _d(kg=1, s=-1).exps: "mass flow",
}

# name -> (factor to SI, dimension). Affine units (degC) are left out on purpose: write kelvin.
_UNITS: dict[str, tuple[float, Dim]] = {
    "s": (1.0, TIME), "ms": (1e-3, TIME), "us": (1e-6, TIME), "ns": (1e-9, TIME),
    "min": (60.0, TIME), "h": (3600.0, TIME),
    "Hz": (1.0, FREQUENCY), "kHz": (1e3, FREQUENCY), "MHz": (1e6, FREQUENCY),
    "m": (1.0, LENGTH), "mm": (1e-3, LENGTH), "cm": (1e-2, LENGTH), "km": (1e3, LENGTH),
    "um": (1e-6, LENGTH), "in": (0.0254, LENGTH), "ft": (0.3048, LENGTH),
    "kg": (1.0, MASS), "g": (1e-3, MASS), "mg": (1e-6, MASS), "lb": (0.45359237, MASS),
    "N": (1.0, FORCE), "kN": (1e3, FORCE), "lbf": (4.4482216152605, FORCE),
    "Pa": (1.0, PRESSURE), "kPa": (1e3, PRESSURE), "MPa": (1e6, PRESSURE),
    "bar": (1e5, PRESSURE), "mbar": (1e2, PRESSURE), "psi": (6894.757293168361, PRESSURE),
    "atm": (101325.0, PRESSURE),
    "J": (1.0, ENERGY), "kJ": (1e3, ENERGY), "MJ": (1e6, ENERGY),
    "Nm": (1.0, ENERGY), "ftlbf": (1.3558179483314004, ENERGY),
    "W": (1.0, POWER), "kW": (1e3, POWER), "hp": (745.6998715822702, POWER),
    "V": (1.0, VOLTAGE), "mV": (1e-3, VOLTAGE), "A": (1.0, CURRENT), "mA": (1e-3, CURRENT),
    "K": (1.0, TEMPERATURE),
    "rad": (1.0, ANGLE), "deg": (math.pi / 180.0, ANGLE), "rev": (2.0 * math.pi, ANGLE),
    "rpm": (2.0 * math.pi / 60.0, ANGULAR_SPEED),
    "L": (1e-3, VOLUME), "cc": (1e-6, VOLUME),
}

# The unit a signal of a dimension is shown in when none is asked for (logs, plots, the run's
# summary): what a test cell reads. A dimension without an entry is shown in SI base units.
_DISPLAY: dict[tuple[int, ...], str] = {
    PRESSURE.exps: "bar", ANGLE.exps: "deg", ANGULAR_SPEED.exps: "rpm", TEMPERATURE.exps: "K",
    TIME.exps: "s", LENGTH.exps: "mm", MASS.exps: "g", _d(kg=1, s=-1).exps: "g/s",
    VOLUME.exps: "L", FORCE.exps: "N", ENERGY.exps: "N*m", POWER.exps: "kW",
    _d(m=1, s=-1).exps: "m/s", VOLTAGE.exps: "V", CURRENT.exps: "A", FREQUENCY.exps: "Hz",
    _d(m=1, s=-2).exps: "m/s^2", _d(rad=1, s=-2).exps: "rad/s^2", _d(m=2).exps: "mm^2",
    _d(m=2, s=-2).exps: "kJ/kg", _d(m=2, s=-2, K=-1).exps: "J/kg/K",
    _d(kg=1, s=-3, K=-1).exps: "W/m^2/K", _d(m=-3, kg=1).exps: "kg/m^3",
    _d(m=3, s=-1).exps: "L/s", _d(kg=1, s=-2).exps: "N/m",
}


def si_unit(dim: Dim) -> str:
    """The dimension in SI base units, as a unit is written (`m^2*kg/s^2`; '' if none)."""
    num = [f"{b}^{e}" if e != 1 else b for b, e in zip(_BASES, dim.exps, strict=True) if e > 0]
    den = [f"{b}^{-e}" if e != -1 else b for b, e in zip(_BASES, dim.exps, strict=True) if e < 0]
    if not num:  # (a unit has no `1`: 1/s^2 is written s^-2)
        return "*".join(f"{b}^{e}" for b, e in zip(_BASES, dim.exps, strict=True) if e < 0)
    return "*".join(num) + "".join(f"/{d}" for d in den)


# Units of cycles (not radians) per second: never shown for, or allowed as the unit of, a
# quantity whose dimension differs from theirs in the angle (units.py's reason for the radian)
_CYCLES = ("Hz", "kHz", "MHz")


def display_unit(dim: Dim | None) -> str:
    """The unit a signal of `dim` is shown in by default ('' for a number). A dimension that
    differs from a named one only in the angle (a torque times an angular speed) is shown in
    the named one's unit (kW), as the radian is a ratio between signals; never in Hz."""
    if dim is None or dim.is_dimensionless:
        return ""
    named = _DISPLAY.get(dim.exps)
    if named is None and dim.exps[-1] != 0:
        named = _DISPLAY.get((*dim.exps[:-1], 0))
        if named in _CYCLES or not any(dim.exps[:-1]):
            named = None
    return named or si_unit(dim)


def shown_in(label: str, unit: str, dim: Dim | None, kind: str = "") -> str | None:
    """A message if `label` (a `kind`, as "parameter "), of `dim`, cannot be shown in `unit`
    (its dimension exactly: rpm is not Hz); None if it can. A signal whose dimension is not
    known may be shown in any unit."""
    try:
        _, want = parse_unit(unit)
    except UnitError as exc:
        return exc.message
    if dim is None or want == dim:
        return None
    # the radian is a ratio between signals (kW for a torque times an angular speed), except
    # for units of cycles: an angular speed is not shown in Hz, nor a frequency in rpm
    if want.exps[:-1] == dim.exps[:-1] and any(dim.exps[:-1]) and \
            unit.split("/")[0].split("*")[0] not in _CYCLES and \
            not (want.exps[-1] != 0 and dim == FREQUENCY):
        return None
    return f"{kind}'{clip(label)}' is {article(str(dim))}; it cannot be shown in {unit} " \
           f"({article(str(want))})"


def unit_factor(unit: str) -> float:
    """The SI value of one `unit` ('' is 1): a value in SI over it is the value in `unit`."""
    return parse_unit(unit)[0] if unit else 1.0


_FACTOR = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\^(-?[0-9]+))?")


class UnitError(BlockcError, ValueError):
    """An unknown or malformed unit; the message names it and suggests close matches."""


@dataclass(frozen=True)
class Quantity:
    value: float
    dim: Dim | None  # None: a plain number, dimension unspecified


MAX_EXPONENT = 24  # of a unit: m^24 is far beyond any physics, and SI factors stay finite


def parse_unit(text: str) -> tuple[float, Dim]:
    """`'kg*m^2'` -> (1.0, dim); raises UnitError naming the first unknown unit."""
    factor, dim = 1.0, DIMENSIONLESS
    pos, sign = 0, 1
    while pos < len(text):
        m = _FACTOR.match(text, pos)
        if m is None:
            raise UnitError(f"malformed unit '{clip(text)}'")
        name, digits = m.group(1), m.group(2) or "1"
        if len(digits.lstrip("-")) > 2 or abs(int(digits)) > MAX_EXPONENT:
            raise UnitError(f"the exponent of '{name}' in '{clip(text)}' is out of range: a "
                            f"unit's exponent is at most {MAX_EXPONENT}")
        exp = int(digits)
        if name not in _UNITS:
            raise UnitError(_unknown_unit_message(name))
        f, d = _UNITS[name]
        factor *= f ** (sign * exp)
        dim = dim * d ** (sign * exp)
        pos = m.end()
        if pos < len(text):
            if text[pos] not in "*/":
                raise UnitError(f"malformed unit '{clip(text)}'")
            sign = 1 if text[pos] == "*" else -1
            pos += 1
            if pos == len(text):
                raise UnitError(f"malformed unit '{clip(text)}'")
    return factor, dim


def scale(value: float, factor: float) -> float:
    """value * factor, dividing by the exact inverse where there is one (100 us -> 1e-4, not
    9.999999999999999e-05), so that frame times in SI are what the user wrote."""
    if 0.0 < factor < 1.0:
        inv = 1.0 / factor
        r = round(inv)
        if abs(inv - r) <= 1e-9 * inv:
            return value / r
    return value * factor


def unit_names() -> list[str]:
    return sorted(_UNITS)


def _unknown_unit_message(name: str) -> str:
    return f"unknown unit '{name}'{did_you_mean(name, _UNITS)}"


_QUANTITY = re.compile(
    r"^\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z_][A-Za-z0-9_^*/-]*)?\s*$"
)


def scaled(value: float, factor: float, written: str) -> float:
    """`scale`, and a UnitError when the value in SI is not a finite number (`1e300 km^24`)."""
    v = scale(value, factor)
    if not math.isfinite(v):
        raise UnitError(f"{written} is out of range: in SI units it is not a finite number")
    return v


def parse_quantity(text: str) -> Quantity:
    """A value such as `10s`, `100 us`, `2.5`, `-3 kg` in SI units; raises UnitError (a
    BlockcError and a ValueError) for anything else."""
    m = _QUANTITY.match(text)
    if m is None:
        raise UnitError(f"'{clip(text)}' is not a number with an optional unit")
    value = float(m.group(1))
    if not math.isfinite(value):
        raise UnitError(f"'{clip(m.group(1))}' is out of range: not a finite number")
    if m.group(2) is None:
        return Quantity(value, None)
    factor, dim = parse_unit(m.group(2))
    return Quantity(scaled(value, factor, f"'{clip(text.strip())}'"), dim)


def article(noun: str) -> str:
    """'a time', 'an angular speed', 'a quantity in m^2/s^2/K', 'a number' (dimensionless)."""
    if noun == "dimensionless":
        return "a number"
    if any(ch in noun for ch in "^*/") or noun in [b for b in _BASES]:
        return f"a quantity in {noun}"
    return f"{'an' if noun[:1].lower() in 'aeiou' else 'a'} {noun}"


def check_dim(got: Dim | None, expected: Dim | None, what: str) -> str | None:
    """A message if `got` cannot stand where `expected` is required, else None."""
    if got is None or expected is None or got == expected:
        return None
    return f"{what} expects {article(str(expected))}, got {article(str(got))}"


def quantity(name: str, value: float | int | bool | str | Quantity) -> Quantity:
    """A parameter value given as a number, a boolean, a text with a unit ("2 kg") or a
    Quantity; a BlockcError naming the parameter for anything else."""
    if isinstance(value, Quantity):
        return value
    if isinstance(value, bool):
        return Quantity(value, None)
    if isinstance(value, int | float):
        if not math.isfinite(value):  # (as a text cannot say: `--set`, a live write alike)
            raise BlockcError(f"parameter {name}: expected a finite number, got {value!r}")
        return Quantity(float(value), None)
    if isinstance(value, str):
        try:
            return parse_quantity(value)
        except UnitError as exc:
            raise BlockcError(f"parameter {name}: {exc.message}") from None
    raise BlockcError(f"parameter {name}: expected a number, got {type(value).__name__}")


def seconds(what: str, value: float | str, allow_zero: bool = False) -> float:
    """A positive (or, with `allow_zero`, non-negative) time in seconds from a number of
    seconds or a text with a time unit ("100 ms"); a BlockcError naming `what` otherwise."""
    if isinstance(value, str):
        try:
            q = parse_quantity(value)
        except UnitError as exc:
            raise BlockcError(f"{what}: {exc.message}") from None
        msg = check_dim(q.dim, TIME, what)
        if msg:
            raise BlockcError(msg)
        value = q.value
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise BlockcError(f"{what} must be a time in seconds, got {value!r}") from None
    if not (math.isfinite(v) and (v > 0 or (allow_zero and v == 0))):
        word = "a non-negative" if allow_zero else "a positive"
        raise BlockcError(f"{what} must be {word} time, got {value}")
    return v
