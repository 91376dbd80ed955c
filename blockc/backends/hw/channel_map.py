"""Channel maps (docs/io.md): how a diagram's channels are wired to one I/O unit's channels, with
calibration, so that one diagram runs on differently wired rigs.

    unit: rig-a
    inputs:                     # the diagram's AI/DI <- the unit's: value = gain * v + offset
      AI0: {from: AI3, gain: 1.02, offset: -0.01}
      DI0: {from: DI5, invert: true}
    outputs:                    # the diagram's AO/DO -> the unit's: v = gain * value + offset
      AO0: {to: AO2, gain: 0.5}
      DO0: {to: DO7}

A channel the map does not name is wired to the unit's channel of the same name, uncalibrated.
`ChannelMap.to_diagram` and `to_unit` apply a map to whole images (analog volts, then lines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ...blocks.io import IMAGE_SIZE, N_ANALOG, N_DIGITAL, image_slot, parse_channel
from ...errors import clip
from ...syntax.yamldoc import AnyKey, YamlDoc

__all__ = ["ChannelMap", "identity", "load"]

_ENTRY_IN = {"from": "the unit's channel", "gain": "a number, not 0", "offset": "a number",
             "invert": "true or false (lines only)"}
_ENTRY_OUT = {"to": "the unit's channel", "gain": "a number, not 0", "offset": "a number",
              "invert": "true or false (lines only)"}


@dataclass
class ChannelMap:
    """Per element of the diagram's image: the unit's element, gain, offset (analog) and
    inversion (lines), for the inputs and for the outputs."""

    unit: str
    in_src: np.ndarray
    in_gain: np.ndarray
    in_offset: np.ndarray
    in_invert: np.ndarray
    out_dst: np.ndarray
    out_gain: np.ndarray
    out_offset: np.ndarray
    out_invert: np.ndarray

    def to_diagram(self, unit_image: np.ndarray) -> np.ndarray:
        """The diagram's input image from the unit's."""
        v = self.in_gain * unit_image[self.in_src] + self.in_offset
        lines = v[N_ANALOG:] > 0.5
        v[N_ANALOG:] = np.where(self.in_invert[N_ANALOG:], ~lines, lines)
        return v

    def to_unit(self, image: np.ndarray) -> np.ndarray:
        """The unit's output image from the diagram's (channels it does not drive: 0)."""
        out = np.zeros(IMAGE_SIZE)
        v = self.out_gain * image + self.out_offset
        lines = image[N_ANALOG:] > 0.5
        v[N_ANALOG:] = np.where(self.out_invert[N_ANALOG:], ~lines, lines)
        sent = self.out_dst >= 0
        out[self.out_dst[sent]] = v[sent]
        return out


def identity(unit: str = "") -> ChannelMap:
    idx = np.arange(IMAGE_SIZE)
    ones, zeros, no = np.ones(IMAGE_SIZE), np.zeros(IMAGE_SIZE), np.zeros(IMAGE_SIZE, bool)
    return ChannelMap(unit, idx.copy(), ones.copy(), zeros.copy(), no.copy(), idx.copy(),
                      ones.copy(), zeros.copy(), no.copy())


def _slot(doc: YamlDoc, node: yaml.Node, kinds: tuple[str, ...], what: str) -> int:
    name = str(doc.value(node))
    parsed = parse_channel(name)
    if parsed is None:
        raise doc.fail(node, f"{what} '{clip(name)}' is not a channel: AI0..AI{N_ANALOG - 1}, "
                             f"AO.., DI0..DI{N_DIGITAL - 1}, DO..")
    if parsed[0] not in kinds:
        raise doc.fail(node, f"{what} '{name}' must be {' or '.join(k + 'n' for k in kinds)}")
    return image_slot(*parsed)


def _number(doc: YamlDoc, node: yaml.Node, what: str) -> float:
    """A finite number (an integer too large for a float, or nan, is refused)."""
    value = doc.value(node)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise doc.fail(node, f"{what} must be a number, got {clip(repr(value))}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise doc.fail(node, f"{what} must be a finite number, got {clip(repr(value))}")
    return number


def load(path: str | Path) -> ChannelMap:
    """Read and check a channel map; every mistake is reported at its line and column."""
    doc = YamlDoc(Path(path), "channel map")
    top = doc.mapping(doc.root, "the channel map", {"unit": "", "inputs": "", "outputs": ""})
    cmap = identity(str(doc.value(top["unit"][1])) if "unit" in top else "")
    for section, own, entry_keys, target in (
            ("inputs", ("AI", "DI"), _ENTRY_IN, "from"),
            ("outputs", ("AO", "DO"), _ENTRY_OUT, "to")):
        if section not in top:
            continue
        taken: dict[int, yaml.Node] = {}
        slot_of: dict[str, int] = {}
        for name, (k, v) in doc.mapping(top[section][1], section, AnyKey()).items():
            slot = _slot(doc, k, own, f"{section[:-1]}")
            slot_of[name] = slot
            entry = doc.mapping(v, f"{section}.{name}", entry_keys)
            if target not in entry:
                raise doc.fail(v, f"{section}.{name}: missing '{target}': the unit's channel")
            kinds = (own[0],) if slot < N_ANALOG else (own[1],)
            unit_slot = _slot(doc, entry[target][1], kinds, target)
            if section == "outputs":
                if unit_slot in taken:
                    first = taken[unit_slot].start_mark
                    raise doc.fail(entry[target][1], f"outputs.{name}: the unit's channel "
                                   f"'{doc.value(entry[target][1])}' is already driven (line "
                                   f"{first.line + 1})")
                taken[unit_slot] = entry[target][1]
            gain, offset, invert = 1.0, 0.0, False
            if "gain" in entry:
                gain = _number(doc, entry["gain"][1], f"{section}.{name}: gain")
                if gain == 0:
                    raise doc.fail(entry["gain"][1], f"{section}.{name}: gain must be a "
                                                     "number other than 0, got 0")
            if "offset" in entry:
                offset = _number(doc, entry["offset"][1], f"{section}.{name}: offset")
            if "invert" in entry:
                invert = doc.value(entry["invert"][1])
                if not isinstance(invert, bool):
                    raise doc.fail(entry["invert"][1], f"{section}.{name}: invert must be "
                                                       "true or false")
                if slot < N_ANALOG:
                    raise doc.fail(entry["invert"][0], f"{section}.{name}: invert is for "
                                                       "digital lines; an analog channel "
                                                       "takes a negative gain")
            if slot >= N_ANALOG and ("gain" in entry or "offset" in entry):
                key = "gain" if "gain" in entry else "offset"
                raise doc.fail(entry[key][0], f"{section}.{name}: a digital line has no "
                                              f"{key} (use invert)")
            if section == "inputs":
                cmap.in_src[slot], cmap.in_gain[slot] = unit_slot, float(gain)
                cmap.in_offset[slot], cmap.in_invert[slot] = float(offset), invert
            else:
                cmap.out_dst[slot], cmap.out_gain[slot] = unit_slot, float(gain)
                cmap.out_offset[slot], cmap.out_invert[slot] = float(offset), invert
        if section == "outputs":
            # an output the map does not name keeps its own channel, unless a named one now
            # drives that channel: then it is not sent (-1)
            named = {slot_of[n] for n in slot_of}
            for slot in range(IMAGE_SIZE):
                if slot not in named and slot in taken:
                    cmap.out_dst[slot] = -1
    return cmap
