"""YAML files whose every mistake is reported at its place, as .blk errors are: a `Span` at the
key or value, rendered as `file:line:col: error: message` with the line and a caret.

Scenario files and channel maps are read through `YamlDoc`: the document is composed (not only
loaded), so each node keeps its position for the messages.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml
from yaml.constructor import SafeConstructor

from ..errors import BlockcError, Note, Span, clip, did_you_mean
from .source import read_text

__all__ = ["AnyKey", "YamlDoc", "finite", "node_span", "yaml_error"]


def finite(value: int | float) -> bool:
    """Whether a YAML number is a finite float (YAML's integers have no bound: one too large
    for a float is not)."""
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def node_span(file: str, node: yaml.Node) -> Span:
    """Where a YAML node is written (to the end of its first line)."""
    start, end = node.start_mark, node.end_mark
    end_col = end.column + 1 if end.line == start.line else start.column + 2
    return Span(file, start.line + 1, start.column + 1, start.line + 1, end_col)


def yaml_error(exc: yaml.YAMLError, text: str, fname: str, what: str,
               span: Span | None = None) -> BlockcError:
    """PyYAML's error as a BlockcError at the line and column its mark gives (marks count from
    0), with the context ("while parsing a flow sequence") as a note at its own mark."""
    if isinstance(exc, yaml.MarkedYAMLError) and (exc.problem_mark or exc.context_mark):
        mark = exc.problem_mark or exc.context_mark
        msg = exc.problem or exc.context or "invalid YAML"
        notes = []
        if exc.problem_mark and exc.context and exc.context_mark:
            c = exc.context_mark
            notes.append(Note(exc.context, Span(fname, c.line + 1, c.column + 1)))
        return BlockcError(f"invalid YAML: {msg}", Span(fname, mark.line + 1, mark.column + 1),
                           notes)
    if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow
        pos = exc.position
        line = text.count("\n", 0, pos) + 1
        col = pos - (text.rfind("\n", 0, pos) + 1) + 1
        return BlockcError(f"invalid YAML: {exc.reason}", Span(fname, line, col))
    return BlockcError(f"invalid YAML in {what}: {exc}", span)


def compose(text: str, fname: str, what: str, span: Span | None = None) -> yaml.Node | None:
    """yaml.compose with the safe loader; a document nested deeper than PyYAML's recursive
    composer can follow (about a thousand levels, far beyond any real file) is a located error,
    not a RecursionError."""
    try:
        return yaml.compose(text, Loader=yaml.SafeLoader)
    except RecursionError:
        raise BlockcError(f"{what} {fname} nests too deeply (YAML nested more than about "
                          f"a thousand levels)", span or Span(fname, 1, 1)) from None


class YamlDoc:
    """The parsed YAML with the position of every node, for located messages."""

    def __init__(self, path: Path, what: str = "file") -> None:
        self.path = path
        text = read_text(path, what)
        try:
            self.root = compose(text, str(path), what)
        except yaml.YAMLError as exc:
            raise yaml_error(exc, text, str(path), f"{what} {path}") from None

    def fail(self, node: yaml.Node | None, message: str) -> BlockcError:
        if node is None:  # no node to point at (an empty document): the file's first line
            empty = " (the file is empty)" if getattr(self, "root", None) is None else ""
            return BlockcError(message + empty, Span(str(self.path), 1, 1))
        return BlockcError(message, node_span(str(self.path), node))

    def value(self, node: yaml.Node) -> Any:
        """The node's value, as yaml.safe_load gives it (an empty value is None)."""
        try:
            return SafeConstructor().construct_document(node)
        except yaml.YAMLError as exc:  # an unknown tag (!m, !!python/...), a bad merge key
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise self.fail(node, f"this value is not plain YAML data: {clip(problem)}"
                            ) from None
        except (ValueError, TypeError, AttributeError, OverflowError):
            # a tagged value that is not one (!!int x, !!timestamp x), an integer of more
            # digits than Python converts, a broken !!binary
            raise self.fail(node, f"this value cannot be read: '{clip(_text_of(node))}' "
                                  f"({_tag_name(node)})") from None

    def mapping(self, node: yaml.Node | None, what: str, allowed: dict[str, Any]
                ) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(node, f"{what} must be a mapping of keys to values")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for k, v in node.value:
            key = str(k.value)
            if key not in allowed:
                raise self.fail(k, f"unknown key '{key}' in {what}"
                                   f"{did_you_mean(key, allowed, n=1)}; the keys are "
                                   f"{', '.join(allowed)}")
            if key in out:
                raise self.fail(k, f"key '{key}' is given twice")
            out[key] = (k, v)
        return out


class AnyKey(dict):
    """`YamlDoc.mapping`'s allowed keys for a mapping whose keys are free (parameter names)."""

    def __contains__(self, key: object) -> bool:
        return True


def _text_of(node: yaml.Node) -> str:
    return node.value if isinstance(node, yaml.ScalarNode) else f"a {node.id}"


def _tag_name(node: yaml.Node) -> str:
    tag = node.tag.removeprefix("tag:yaml.org,2002:")
    return {"int": "not a whole number within range", "float": "not a number",
            "timestamp": "not a date", "binary": "not base64 data"}.get(tag, f"as {tag}")
