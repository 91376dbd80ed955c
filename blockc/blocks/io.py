"""I/O processor: A/D and D/A converters and digital lines on the I/O bus images.

A diagram talks to the world only through these blocks. The backend fills the input image before
a frame and takes the output image after it (docs/semantics.md, "I/O"). The image is one float64
array per direction: analog channels 0..63 in volts, then digital lines 0..63 as 0.0/1.0.
Quantization and saturation are part of the converter blocks, so a controller sees the same
numbers in simulation as on the rig; `bits = 0` is an ideal converter (a plant driving a sensor
voltage onto the trunkline).
"""

from __future__ import annotations

import re

from ..errors import BlockcError, Note
from ..ir import BOOL, Node
from ..ir.dims import D, DimQuery, fixed, times
from ..units import VOLTAGE
from .base import Block, EmitContext, choice, param, port, static

__all__ = ["Adc", "Dac", "Din", "Dout", "BLOCKS", "N_ANALOG", "N_DIGITAL", "IMAGE_SIZE",
           "check_channels", "channel_name", "image_slot", "input_slot", "parse_channel"]

N_ANALOG = 64
N_DIGITAL = 64
IMAGE_SIZE = N_ANALOG + N_DIGITAL


def channel_name(kind: str, ch: int) -> str:
    """`AI3`, `AO0`, `DI5`, `DO1`: how channels are named in options, maps and messages."""
    return f"{kind}{ch}"


def parse_channel(name: str) -> tuple[str, int] | None:
    """("AI", 3) for "AI3"; None for a name that is not a channel or is out of range."""
    m = re.fullmatch(r"(AI|AO|DI|DO)(\d{1,3})", name)  # (a 5000-digit number is not one)
    if m is None or int(m.group(2)) >= (N_ANALOG if m.group(1)[0] == "A" else N_DIGITAL):
        return None
    return m.group(1), int(m.group(2))


def input_slot(name: str, buses: list[str]) -> int | None:
    """The image element of an input channel named `AI3` (one diagram, `buses` empty) or
    `ctl.AI3` (a part of a system); None if the name is not one."""
    part, _, channel = name.rpartition(".")
    parsed = parse_channel(channel)
    if parsed is None or parsed[0] not in ("AI", "DI") or (part or None) not in (buses or [None]):
        return None
    return image_slot(*parsed, buses.index(part) if buses else 0)


def image_slot(kind: str, ch: int, bus: int = 0) -> int:
    """The element of an image a channel is: analog channels first, then the digital lines; in
    a system (blockc/passes/merge.py) each part's bus is its own region of the images."""
    return bus * IMAGE_SIZE + (ch if kind[0] == "A" else N_ANALOG + ch)


def _converter_lines(node: Node, c: EmitContext, v: str, source: str) -> list[str]:
    """Saturate `source` volts to the range and quantize it to the converter's codes, into `v`."""
    bits = node.statics["bits"]
    lo = f"(-{c.par('range')})" if node.statics["polarity"] == "bipolar" else "0.0"
    hi = c.par("range")
    lines = [f"{v} = clamp_({source}, {lo}, {hi})"]
    if bits > 0:
        levels = 2**bits
        lsb = c.local("lsb")
        # codes 0 .. 2^bits - 1 from the bottom of the range; full scale maps to the top code
        lines += [f"{lsb} = ({hi} - {lo}) / {levels}.0",
                  f"{v} = {lo} + {lsb} * clamp_(floor_(({v} - {lo}) / {lsb}), 0.0, "
                  f"{levels - 1}.0)"]
    return lines


_CONVERTER_ARGS = (
    static("ch", doc="channel number (0..63)", minimum=0, maximum=N_ANALOG - 1),
    param("range", 10.0, "full scale in volts: +-range (bipolar) or 0..range", dim=VOLTAGE),
    static("bits", 12, "resolution in bits (0: ideal, no quantization)", minimum=0, maximum=24),
    choice("polarity", ("bipolar", "unipolar"), "bipolar", "input span around zero or from zero"),
    param("scale", 1.0, "engineering units per volt"),
    param("offset", 0.0, "engineering value at 0 V"),
)


def _engineering(q: DimQuery) -> D:
    """What a converter's volts are in engineering units: its scale (per volt) times a volt."""
    return times(q.arg("scale"), fixed(VOLTAGE, "a channel's volts"))


class _IoBlock(Block):
    io_kind: str  # AI | AO | DI | DO
    instance_statics = ("ch",)

    def instance_constants(self, node: Node) -> dict[str, int]:
        return {"slot": image_slot(self.io_kind, node.statics["ch"], node.statics.get("bus", 0))}


class Adc(_IoBlock):
    name = "ADC"
    family = "I/O"
    summary = "A/D converter: y = scale * quantize(saturate(input volts on channel ch)) + offset"
    details = ("Reads analog input channel `ch` of the input image (volts), saturates it to the "
               "converter's range, quantizes it to `bits` (codes counted from the bottom of the "
               "range, LSB = span / 2^bits) and converts it to engineering units. Sampled at "
               "the start of the frame and held over it.")
    sampled = True
    args = _CONVERTER_ARGS
    io_kind = "AI"

    def output_dim(self, node: Node, q: DimQuery) -> D:
        # y = scale * volts + offset: a scale in bar/V gives bar
        return q.agree(("scale times volts", _engineering(q)), "offset")

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        if values["range"] <= 0:
            raise self.fail(node, "range", f"range must be positive, got {values['range']:g} V")
        if values["scale"] == 0:
            raise self.fail(node, "scale", "scale must not be zero")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        v = c.local("v")
        src = f"{c.image_in}[{c.const('slot')}]"
        return [*_converter_lines(node, c, v, src),
                f"{c.out} = {c.par('scale')} * {v} + {c.par('offset')}"]


class Dac(_IoBlock):
    name = "DAC"
    family = "I/O"
    summary = "D/A converter: channel ch = quantize(saturate((value - offset) / scale)) volts"
    details = ("Converts `value` (engineering units) to volts, saturates and quantizes it like "
               "the ADC, and writes it to analog output channel `ch` of the output image. The "
               "block's output is the voltage written. On a fault the run writes `safe` (in "
               "engineering units, converted the same way) before it stops.")
    sampled = True
    args = (port("value", "the value to output (engineering units)"), *_CONVERTER_ARGS,
            param("safe", 0.0, "value written on a fault (throttle closed, fuel off)"))
    io_kind = "AO"

    check_values = Adc.check_values

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree("value", ("scale times volts", _engineering(q)), "offset", "safe")
        return fixed(VOLTAGE, "the voltage written")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        v = c.local("v")
        volts = f"({c.inp('value')} - {c.par('offset')}) / {c.par('scale')}"
        return [*_converter_lines(node, c, v, volts), f"{c.out} = {v}",
                f"{c.image_out}[{c.const('slot')}] = {v}"]

    def emit_safe(self, node: Node, c: EmitContext) -> list[str]:
        v = c.local("v")
        volts = f"({c.par('safe')} - {c.par('offset')}) / {c.par('scale')}"
        return [*_converter_lines(node, c, v, volts), f"{c.image_out}[{c.const('slot')}] = {v}"]


class Din(_IoBlock):
    name = "DIN"
    family = "I/O"
    summary = "digital input: y = line ch of the input image is high"
    details = "True when digital input line `ch` is above 0.5. Sampled at the start of the frame."
    sampled = True
    output_type = BOOL
    args = (static("ch", doc="line number (0..63)", minimum=0, maximum=N_DIGITAL - 1),)
    io_kind = "DI"

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.image_in}[{c.const('slot')}] > 0.5"]


class Dout(_IoBlock):
    name = "DOUT"
    family = "I/O"
    summary = "digital output: line ch = value (1.0 or 0.0); y = value"
    details = "Writes digital output line `ch`; on a fault the run writes `safe` before it stops."
    sampled = True
    output_type = BOOL
    args = (port("value", "the level to output (a condition)", type=BOOL),
            static("ch", doc="line number (0..63)", minimum=0, maximum=N_DIGITAL - 1),
            choice("safe", ("low", "high"), "low", "level written on a fault"))
    io_kind = "DO"

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.inp('value')}",
                f"{c.image_out}[{c.const('slot')}] = 1.0 if {c.out} else 0.0"]

    def emit_safe(self, node: Node, c: EmitContext) -> list[str]:
        level = "1.0" if node.statics["safe"] == "high" else "0.0"
        return [f"{c.image_out}[{c.const('slot')}] = {level}"]


def check_channels(nodes: list[Node]) -> list[BlockcError]:
    """Two blocks may read one input channel, but only one may drive an output channel."""
    errors: list[BlockcError] = []
    drivers: dict[str, Node] = {}
    for node in nodes:
        kind = getattr(node.block, "io_kind", None)
        if kind not in ("AO", "DO"):
            continue
        name = channel_name(kind, node.statics["ch"])
        if name in drivers:
            errors.append(BlockcError(
                f"output channel {name} is written by two blocks, '{drivers[name].name}' and "
                f"'{node.name}'", node.span,
                [Note(f"'{drivers[name].name}' writes it here", drivers[name].span)]))
        else:
            drivers[name] = node
    return errors


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Adc, Dac, Din, Dout]
