"""The values of command-line options that argparse leaves as text: `NAME=VALUE` pairs and
comma-separated lists, each mistake an error naming its option."""

from __future__ import annotations

from ..errors import BlockcError

__all__ = ["pairs", "set_pairs", "log_list"]


def pairs(items: list[str], option: str, example: str) -> dict[str, str]:
    """`NAME=VALUE` options as a dict; a malformed one is an error naming the option."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise BlockcError(f"{option} expects NAME=VALUE (such as {example}), got '{item}'")
        out[name] = value.strip()
    return out


def set_pairs(items: list[str]) -> dict[str, str]:
    return pairs(items, "--set", "kp=2.5 or m=2kg")


def log_list(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise BlockcError("--log expects signal names separated by commas")
    return names
