"""docs/blocks.md is generated from the registry; it must match what the code says."""

from __future__ import annotations

from blockc.blocks import REGISTRY
from blockc.blocks.reference import blocks_markdown, blocks_text
from tests.conftest import ROOT


def test_blocks_md_is_current() -> None:
    on_disk = (ROOT / "docs" / "blocks.md").read_text(encoding="utf-8")
    assert on_disk == blocks_markdown(), (
        "docs/blocks.md is stale: run  python -m blockc blocks --markdown > docs/blocks.md")


def test_every_block_is_listed_with_its_arguments() -> None:
    text = blocks_text()
    md = blocks_markdown()
    for name, block in REGISTRY.items():
        assert f"### {name}" in md
        assert f"{name}(" in text
        for a in block.args:
            assert f"| `{a.name}` |" in md
        assert block.summary, f"{name} has no summary"
        for a in block.args:
            assert a.doc, f"{name}.{a.name} has no description"
