"""Every ```blk example in docs/language.md (and README.md, if it has any) compiles and runs.

- ```blk       a diagram: compiled with blockc.compile_string and run for a short time; its
               log must be finite. If its first line is `# error` (optionally `# error: TEXT`)
               it must instead be rejected with a BlockcError (whose message contains TEXT).
- ```blk-lib   a library of subsystems: parsed, and each subsystem elaborated and sorted inside
               a tiny diagram around it (no numba compile).

Examples are compiled under a file name inside the document's directory, so relative imports and
table files resolve from there (the loader resolves them against the importing file's directory).
Compiled programs go to the session's private cache (tests/conftest.py sets BLOCKC_CACHE_DIR).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.elab.elaborate import elaborate
from blockc.errors import BlockcError
from blockc.passes.schedule import schedule
from blockc.syntax.loader import Loader
from blockc.syntax.parser import parse_text

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "docs" / "language.md", ROOT / "README.md"]
RUN_SECONDS = 0.01

# Examples that document intended behaviour which blockc does not deliver yet, by diagram name.
# strict: once the bug is fixed the test fails, as a reminder to delete the entry.
KNOWN_BUGS: dict[str, str] = {}

_FENCE = re.compile(r"^```[ \t]*([A-Za-z0-9_-]*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
_ERROR = re.compile(r"^#\s*error\b:?\s*(.*)$")
_DIAGRAM = re.compile(r"^\s*diagram\s+([A-Za-z_][A-Za-z0-9_]*)", re.M)


@dataclass(frozen=True)
class Example:
    doc: Path
    line: int
    tag: str
    text: str

    @property
    def id(self) -> str:
        return f"{self.doc.name}:{self.line}"

    @property
    def compile_name(self) -> str:
        # A file name in the document's directory: relative paths in the example resolve there.
        return str(self.doc.parent / f"{self.doc.stem}_line{self.line}.blk")

    @property
    def expected_error(self) -> str | None:
        """None for a runnable example; the expected message fragment ('' = any) otherwise."""
        first = self.text.lstrip("\n").split("\n", 1)[0].strip()
        m = _ERROR.match(first)
        return m.group(1).strip() if m else None

    @property
    def diagram(self) -> str | None:
        m = _DIAGRAM.search(self.text)
        return m.group(1) if m else None


def _examples() -> list[Example]:
    out = []
    for doc in DOCS:
        if not doc.exists():
            continue
        text = doc.read_text(encoding="utf-8")
        for m in _FENCE.finditer(text):
            tag = m.group(1)
            if tag in ("blk", "blk-lib"):
                line = text.count("\n", 0, m.start()) + 1
                out.append(Example(doc, line, tag, m.group(2)))
    return out


EXAMPLES = _examples()
RUNNABLE = [e for e in EXAMPLES if e.tag == "blk" and e.expected_error is None]
REJECTED = [e for e in EXAMPLES if e.tag == "blk" and e.expected_error is not None]
LIBRARIES = [e for e in EXAMPLES if e.tag == "blk-lib"]


def _params(examples: list[Example]):
    params = []
    for e in examples:
        marks = []
        if e.diagram in KNOWN_BUGS:
            marks.append(pytest.mark.xfail(reason=KNOWN_BUGS[e.diagram], strict=True))
        params.append(pytest.param(e, id=e.id, marks=marks))
    return params


def test_examples_found():
    assert len(RUNNABLE) >= 15, "docs/language.md should have a runnable example per construct"
    assert REJECTED and LIBRARIES
    names = [e.diagram for e in RUNNABLE]
    assert len(names) == len(set(names)), "give every runnable example its own diagram name"
    every = {e.diagram for e in EXAMPLES}
    assert set(KNOWN_BUGS) <= every, "KNOWN_BUGS names an example that no longer exists"


@pytest.mark.parametrize("example", _params(RUNNABLE))
def test_example_runs(example: Example):
    program = blockc.compile_string(example.text, example.compile_name)
    result = program.run(RUN_SECONDS)
    assert len(result) == round(RUN_SECONDS / program.frame) + 1
    assert np.isfinite(result.data).all(), f"non-finite values logged by {example.id}"


@pytest.mark.parametrize("example", _params(REJECTED))
def test_example_is_rejected(example: Example):
    with pytest.raises(BlockcError) as info:
        blockc.compile_string(example.text, example.compile_name)
    assert example.expected_error in str(info.value)


def _ports(unit, kind: str) -> list[str]:
    return [name for s in unit.body if getattr(s, "kind", None) == kind
            for name, _ in getattr(s, "names", ())]


@pytest.mark.parametrize("example", _params(LIBRARIES))
def test_library_elaborates(example: Example):
    source = parse_text(example.text, example.compile_name)
    assert source.definitions and all(u.kind == "subsystem" for u in source.definitions), \
        "a blk-lib example holds subsystems only"
    # Instantiate every subsystem once (all inputs 0) and sort the result: no numba needed.
    lines = ["diagram lib_check"]
    for i, unit in enumerate(source.definitions):
        zeros = ", ".join("0" for _ in _ports(unit, "input"))
        lines.append(f"  inst{i} = {unit.name}({zeros})")
    text = example.text + "\n" + "\n".join(lines) + "\nend\n"
    loader = Loader()
    ir = elaborate(loader.load_text(text, example.compile_name), loader, {})
    schedule(ir)


def test_reference_is_complete():
    """The reference names every function, unit and method that blockc knows (the blocks are
    in the generated docs/blocks.md, checked by blocks/test_reference.py)."""
    from blockc.ir import METHODS
    from blockc.ir.ops import FUNCTIONS
    from blockc.units import unit_names

    doc = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    missing = [f"function {f}" for f in FUNCTIONS if f"`{f}(" not in doc]
    missing += [f"unit {u}" for u in unit_names() if f"| `{u}` |" not in doc]
    missing += [f"method {m}" for m in METHODS if f"`{m}`" not in doc]
    assert not missing, f"docs/language.md does not mention: {', '.join(missing)}"


def test_limits_table_states_the_limits_blockc_checks():
    from blockc import limits

    text = (ROOT / "docs" / "language.md").read_text()
    section = text.split("## 15a. Limits", 1)[1].split("\n## ", 1)[0]
    values = dict(re.findall(r"^\| ([^|]+?) \| ([^|]+?) \|", section, re.M))
    assert values["size of a diagram, table, scenario or channel-map file"] == \
        f"{limits.MAX_TEXT_BYTES // 2**20} MiB"
    stated = {"brackets inside brackets in one statement (calls, lists, parentheses)":
              limits.MAX_NESTING,
              "operators in one statement (a sum of 10,001 terms has 10,000)": limits.MAX_OPERATORS,
              "subsystems inside subsystems": limits.MAX_SUBSYSTEM_DEPTH,
              "blocks of the elaborated diagram": limits.MAX_BLOCKS,
              "instances of one `for` loop": limits.MAX_INSTANCES}
    for row, value in stated.items():
        assert values[row] == str(value), row
    assert 2 ** int(values["frames of a run, of a task's period or offset, of a decimation"]
                    .removeprefix("2^")) == limits.MAX_FRAMES
