"""Bad input in for loops and indexed names: one clear error each, at its place."""

from __future__ import annotations

import pytest

from tests.test_errors import assert_at, assert_says, check_text, errors_of, one_error

SUB = """\
subsystem s
  input u
  output y
  param g = 1
  y = g * u
end
"""

# Each body goes after SUB in `diagram d`; `^` marks where the error must point (it is removed).
CASES = [
    ("for k in 0..3\n    c[k] = s(u = 1, g = k)\n  end\n  y = c[^4].y",
     ["index 4 is out of range", "'c' is defined for 0..3"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = c[^-1]", ["index -1 is out of range"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = c[^1.5]", ["index must be a whole number"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = c[^TIME()]",
     ["index must be a constant", "not a signal"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = ^c",
     ["'c' is defined in a for loop for 0..3", "index it"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = ^c.y", ["'c' is defined in a for loop"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = 2 * ^c[*].y",
     ["c[*] stands for every instance", "sum()"]),
    ("for k in 0..3\n    c[k] = 2 * k\n  end\n  y = ^sum(c)", ["sum() takes every instance"]),
    ("x = 1\n  y = ^x[0]", ["'x' is not defined in a for loop, so it cannot be indexed"]),
    ("for k in 0..3\n    c[^k + 1] = 2\n  end",
     ["index of a replicated definition must be the loop variable", "c[k]"]),
    ("for k in 0..3\n    ^c = 2\n  end", ["write c[k] = ..."]),
    ("^c[0] = 2", ["inside a for loop"]),
    ("for k in ^3..0\n    c[k] = 2\n  end", ["empty range 3..0"]),
    ("for k in 0..^N\n    c[k] = 2\n  end\n  param N = 5000", ["at most 4096 instances"]),
    ("for k in 0..^1.5\n    c[k] = 2\n  end", ["whole number"]),
    ("for k in ^0 s..3 s\n    c[k] = 2\n  end", ["without a unit"]),
    ("for k in 0..3\n    ^for j in 0..1\n      c[j] = 2\n    end\n  end", ["cannot be nested"]),
    ("for k in 0..3\n    ^param p = 2\n  end", ["holds replicated definitions"]),
    ("for k in 0..3\n    c[k] = 2\n  end\n  ^c = 3", ["'c' is defined twice"]),
    ("for k in 0..3\n    c[k] = 2 * ^nosuch\n  end", ["unknown name 'nosuch'"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  log c[^5].y", ["index 5 is out of range"]),
    ("for k in 0..3\n    c[k] = s(u = 1)\n  end\n  y = ^c[2].z",
     ["'z' is not an output of instance 'c[2]'"]),
]


@pytest.mark.parametrize(("body", "words"), CASES)
def test_replication_errors(body: str, words: list[str]) -> None:
    text = SUB + "\ndiagram d\n  " + body + "\nend\n"
    before = text[:text.index("^")]
    line, col = before.count("\n") + 1, len(before) - before.rfind("\n")
    err = one_error(text.replace("^", "", 1))
    assert_at(err, line, col)
    assert_says(err, *words)


def test_an_output_channel_written_by_every_instance() -> None:
    errs = errors_of(check_text, SUB + "\ndiagram d\n  for k in 0..3\n    c[k] = DAC(1, ch = 1)"
                     "\n  end\nend\n")
    assert len(errs) == 3  # instances 1, 2 and 3 each clash with instance 0
    for k, err in enumerate(errs, start=1):
        assert_at(err, 10, 12)
        assert_says(err, "output channel AO1 is written by two blocks", "'c[0]'", f"'c[{k}]'")


def test_output_channels_by_index_do_not_clash() -> None:
    ir, _ = check_text(SUB + "\ndiagram d\n  for k in 0..3\n    c[k] = DAC(1, ch = 2 * k)"
                       "\n  end\nend\n")
    assert sorted(n.statics["ch"] for n in ir.nodes if n.kind == "DAC") == [0, 2, 4, 6]
