"""YAML files whose every mistake is reported at its place: file:line:col of the key or value.

Scenario files and channel maps are read through `YamlDoc`: the document is composed (not only
loaded), so each node keeps its position for the messages.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import yaml

from ..errors import BlockcError

__all__ = ["AnyKey", "YamlDoc"]


class YamlDoc:
    """The parsed YAML with the position of every node, for located messages."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise BlockcError(f"cannot read scenario {path}: {exc.strerror}") from None
        try:
            self.root = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
            problem = getattr(exc, "problem", None) or str(exc)
            raise BlockcError(f"{where}: not valid YAML: {problem}") from None

    def fail(self, node: yaml.Node | None, message: str) -> BlockcError:
        if node is None:
            return BlockcError(f"{self.path}: {message}")
        m = node.start_mark
        return BlockcError(f"{self.path}:{m.line + 1}:{m.column + 1}: {message}")

    def value(self, node: yaml.Node) -> Any:
        return yaml.safe_load(yaml.serialize(node))

    def mapping(self, node: yaml.Node | None, what: str, allowed: dict[str, Any]
                ) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(node, f"{what} must be a mapping of keys to values")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for k, v in node.value:
            key = str(k.value)
            if key not in allowed:
                close = difflib.get_close_matches(key, list(allowed), n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise self.fail(k, f"unknown key '{key}' in {what}{hint}; the keys are "
                                   f"{', '.join(allowed)}")
            if key in out:
                raise self.fail(k, f"key '{key}' is given twice")
            out[key] = (k, v)
        return out


class AnyKey(dict):
    """`YamlDoc.mapping`'s allowed keys for a mapping whose keys are free (parameter names)."""

    def __contains__(self, key: object) -> bool:
        return True
