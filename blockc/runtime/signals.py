"""Helpers for signal sources and filters (noise generators and the like)."""

from __future__ import annotations

__all__ = ["HELPERS", "PYTHON_IMPLS"]

HELPERS: tuple[str, ...] = ()
PYTHON_IMPLS: dict = {}
