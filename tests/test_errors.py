"""Bad input: every user mistake is a `BlockcError` with a clear message at the right place.

Most tests stop after parsing, elaboration and sorting (what `blockc check` does), so they need no
numba compilation. Every test pins the line and column of the reported error and checks that the
message says what is wrong. The CLI tests run `python -m blockc` in a subprocess; the last tests
check that text in a diagram cannot reach the generated module as code.
"""

from __future__ import annotations

import ast as pyast
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import blockc
from blockc import BlockcError, CompileErrors
from blockc.elab.elaborate import elaborate
from blockc.passes.schedule import schedule
from blockc.syntax.loader import Loader
from blockc.units import quantity

NAME = "t.blk"


@pytest.fixture(autouse=True)
def _cache_dir(tmp_path_factory, monkeypatch):
    """Compiled modules go to a temporary cache, never to the user's."""
    monkeypatch.setenv("BLOCKC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "blockc-cache"))


# ---------------------------------------------------------------------------- helpers


def check_text(text: str, name: str = NAME, **params):
    """Parse, elaborate and sort diagram text, like `blockc check` (no code generation)."""
    loader = Loader()
    files = loader.load_text(textwrap.dedent(text), name)
    ir = elaborate(files, loader, {k: quantity(k, v) for k, v in params.items()})
    return ir, schedule(ir)


def check_file(path: Path, **params):
    """The same for a file on disk (imports and table files are resolved beside it)."""
    loader = Loader()
    files = loader.load(Path(path))
    ir = elaborate(files, loader, {k: quantity(k, v) for k, v in params.items()})
    return ir, schedule(ir)


def errors_of(fn, *args, **kwargs) -> list[BlockcError]:
    """The errors `fn(...)` reports (it must raise a BlockcError)."""
    with pytest.raises(BlockcError) as info:
        fn(*args, **kwargs)
    err = info.value
    errs = list(err.errors) if isinstance(err, CompileErrors) else [err]
    assert errs
    for e in errs:
        assert isinstance(e, BlockcError)
        assert e.message
    return errs


def only(errs: list[BlockcError]) -> BlockcError:
    """The one error of a list; a cascade of follow-up errors is itself a defect."""
    assert len(errs) == 1, "expected exactly one error, got:\n" + "\n".join(map(str, errs))
    return errs[0]


def one_error(text: str, **params) -> BlockcError:
    return only(errors_of(check_text, text, **params))


def assert_at(err: BlockcError, line: int, col: int, file: str | Path = NAME) -> None:
    assert err.span is not None, f"error has no location: {err.message}"
    got = (err.span.file, err.span.line, err.span.col)
    assert got == (str(file), line, col), f"at {err.span}, expected {file}:{line}:{col}: {err}"


def assert_says(err: BlockcError, *words: str) -> None:
    for w in words:
        assert w in err.message, f"{w!r} not in message {err.message!r}"


def write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------- syntax


def test_syntax_missing_end():
    err = one_error("""\
        diagram d
          x = INT(1)
        """)
    # the file ends right after 'INT(1)': the error points there and says 'end' was expected
    assert_at(err, 2, 13)
    assert_says(err, "unexpected end of file", "expected", "'end'")


def test_syntax_stray_token():
    err = one_error("""\
        diagram d
          x = INT(1) )
        end
        """)
    assert_at(err, 2, 14)
    assert_says(err, "unexpected ')'", "expected", "end of line")


def test_syntax_unclosed_parenthesis_has_note_at_open_bracket():
    err = one_error("""\
        diagram d
          x = INT((1 + 2)
          y = 3
        end
        """)
    # the statement runs on into the next line, where 'y' cannot follow
    assert_at(err, 3, 3)
    assert_says(err, "unexpected 'y'", "expected", "')'")
    assert len(err.notes) == 1
    note = err.notes[0]
    assert "'('" in note.message and "opened here" in note.message
    assert (note.span.line, note.span.col) == (2, 10)  # the '(' of INT, still open


def test_syntax_unclosed_parenthesis_before_end():
    err = one_error("""\
        diagram d
          x = INT(1
        end
        """)
    assert_at(err, 3, 1)
    # the file does not end here: the unexpected token is the keyword 'end'
    assert "end of file" not in err.message, err.message
    assert_says(err, "'end'")
    assert [(n.span.line, n.span.col) for n in err.notes] == [(2, 10)]


def test_syntax_unclosed_bracket_note():
    err = one_error("""\
        diagram d
          w = TAB1(1, x = [0, 1, y = [1, 2])
        end
        """)
    assert_at(err, 2, 28)
    assert_says(err, "unexpected '='")
    assert [(n.span.line, n.span.col) for n in err.notes] == [(2, 19)]
    assert "'['" in err.notes[0].message


def test_syntax_character_outside_identifiers():
    err = one_error("""\
        diagram d
          é = 1
        end
        """)
    assert_at(err, 2, 3)
    assert_says(err, "unexpected character 'é'")


# ---------------------------------------------------------------------------- unknown names


def test_unknown_block():
    err = one_error("""\
        diagram d
          x = FOO(1)
        end
        """)
    assert_at(err, 2, 7)
    assert_says(err, "unknown block or function 'FOO'")


def test_unknown_signal_suggests_close_name():
    err = one_error("""\
        diagram d
          speed = 1
          y = sped + 1
        end
        """)
    assert_at(err, 3, 7)
    assert_says(err, "unknown name 'sped'", "did you mean 'speed'")


def test_unknown_function_suggests_close_name():
    err = one_error("""\
        diagram d
          y = sinn(1)
        end
        """)
    assert_at(err, 2, 7)
    assert_says(err, "'sinn'", "did you mean", "'sin'")


def test_unknown_logged_signal():
    err = one_error("""\
        diagram d
          speed = 1
          log sped
        end
        """)
    assert_at(err, 3, 7)
    assert_says(err, "unknown signal 'sped'", "did you mean 'speed'")


# ---------------------------------------------------------------------------- arguments


def test_too_many_positional_arguments():
    err = one_error("""\
        diagram d
          y = LIMIT(1, 2, 3, 4)
        end
        """)
    assert_at(err, 2, 22)  # the first argument too many
    assert_says(err, "LIMIT", "at most 3", "got 4")


def test_unknown_named_argument():
    err = one_error("""\
        diagram d
          y = INT(1, icc = 2)
        end
        """)
    assert_at(err, 2, 14)
    assert_says(err, "no argument 'icc'", "did you mean 'ic'")


def test_argument_given_twice():
    err = one_error("""\
        diagram d
          y = INT(1, ic = 2, ic = 3)
        end
        """)
    assert_at(err, 2, 22)  # the second 'ic'
    assert_says(err, "'ic'", "twice")


def test_missing_required_argument():
    err = one_error("""\
        diagram d
          y = INT(ic = 2)
        end
        """)
    assert_at(err, 2, 7)
    assert_says(err, "INT", "missing argument 'u'")


def test_function_argument_count():
    err = one_error("""\
        diagram d
          y = sin(1, 2)
        end
        """)
    assert_at(err, 2, 7)
    assert_says(err, "sin()", "1 argument", "got 2")


def test_subsystem_argument_errors_are_all_reported():
    errs = errors_of(check_text, """\
        subsystem s
          input a, b
          output y
          y = a + b
        end
        diagram d
          w = s(1, 2, 3)
          v = s(1)
          u = s(1, c = 2)
        end
        """)
    assert [(e.span.line, e.span.col) for e in errs] == [(7, 15), (8, 7), (9, 12)]
    assert_says(errs[0], "subsystem 's'", "at most 2")
    assert_says(errs[1], "subsystem 's'", "missing argument 'b'")
    assert_says(errs[2], "subsystem 's'", "no argument 'c'")


# ---------------------------------------------------------------------------- duplicates


def test_duplicate_signal():
    err = one_error("""\
        diagram d
          y = 1
          y = 2
        end
        """)
    assert_at(err, 3, 3)
    assert_says(err, "'y'", "defined twice")
    assert [(n.span.line, n.span.col) for n in err.notes] == [(2, 3)]
    assert "first defined here" in err.notes[0].message


def test_duplicate_param_then_signal():
    err = one_error("""\
        diagram d
          param a = 1
          a = 2
        end
        """)
    assert_at(err, 3, 3)
    assert_says(err, "'a'", "defined twice")
    assert [(n.span.line, n.span.col) for n in err.notes] == [(2, 9)]


def test_duplicate_signal_then_param():
    err = one_error("""\
        diagram d
          a = 2
          param a = 1
        end
        """)
    # the second definition (in the text) is the error; the note points at the first
    assert_at(err, 3, 9)
    assert_says(err, "'a'", "defined twice")
    assert [(n.span.line, n.span.col) for n in err.notes] == [(2, 3)]
    assert "first defined here" in err.notes[0].message


# ---------------------------------------------------------------------------- recursion


def test_subsystem_instantiates_itself_directly():
    err = one_error("""\
        subsystem s
          input a
          output y
          z = s(a)
          y = z
        end
        diagram d
          w = s(1)
        end
        """)
    assert_at(err, 4, 7)
    assert_says(err, "subsystem 's' instantiates itself", "s -> s")


def test_subsystem_instantiates_itself_through_another():
    err = one_error("""\
        subsystem p
          input a
          output y
          z = q(a)
          y = z
        end
        subsystem q
          input a
          output y
          z = p(a)
          y = z
        end
        diagram d
          w = p(1)
        end
        """)
    assert_at(err, 10, 7)  # where q instantiates p again
    assert_says(err, "instantiates itself", "p -> q -> p")


# ---------------------------------------------------------------------------- units


def test_unknown_unit():
    err = one_error("""\
        diagram d
          param a = 1 foo
        end
        """)
    assert_at(err, 2, 15)
    assert_says(err, "unknown unit 'foo'")


def test_unknown_unit_suggests_close_name():
    err = one_error("""\
        diagram d
          y = 2 kgg * 3
        end
        """)
    assert_at(err, 2, 9)
    assert_says(err, "unknown unit 'kgg'", "did you mean 'kg'")


def test_frame_with_wrong_unit():
    err = one_error("""\
        diagram d
          frame 10 kg
        end
        """)
    assert_at(err, 2, 9)
    assert_says(err, "frame", "time", "mass")


def test_block_parameter_with_wrong_unit():
    err = one_error("""\
        diagram d
          y = STEP(at = 3 m)
        end
        """)
    assert_at(err, 2, 17)
    assert_says(err, "STEP", "'at'", "time", "length")


def test_adding_non_convertible_units():
    err = one_error("""\
        diagram d
          param a = 1 s + 2 m
        end
        """)
    assert_at(err, 2, 13)
    assert_says(err, "cannot add", "time", "length")


def test_adding_non_convertible_unit_parameters():
    err = one_error("""\
        diagram d
          param a = 1 s, b = 2 m
          param c = a + b
        end
        """)
    assert_at(err, 3, 13)
    assert_says(err, "cannot add", "time", "length")


# ---------------------------------------------------------------------------- algebraic loops


def test_algebraic_loop_names_every_signal_and_line():
    err = one_error("""\
        diagram d
          alpha = beta + 1
          beta = gamma
          gamma = 2 * alpha
        end
        """)
    assert_at(err, 2, 3)
    assert_says(err, "algebraic loop", "alpha", "beta", "gamma", "INT", "DELAY")
    assert sorted(n.span.line for n in err.notes) == [2, 3, 4]
    for name in ("alpha", "beta", "gamma"):
        assert any(f"'{name}'" in n.message for n in err.notes), name


def test_algebraic_loop_of_one_block():
    err = one_error("""\
        diagram d
          a = LIMIT(a, 0, 1)
        end
        """)
    assert_at(err, 2, 7)
    assert_says(err, "algebraic loop", "a -> a")


def test_algebraic_loop_through_a_subsystem():
    err = one_error("""\
        subsystem gain
          input u
          output y
          y = 2 * u
        end
        diagram d
          g = gain(b)
          b = g + 1
        end
        """)
    assert_at(err, 7, 12)  # the input expression of the instance
    assert_says(err, "algebraic loop", "g.u", "g.y", "b")
    assert sorted(n.span.line for n in err.notes) == [4, 7, 8]


@pytest.mark.parametrize("state", ["INT(b)", "DINT(b)", "DELAY(b)", "DELAY(b, n = 3)"])
def test_loop_broken_by_a_state_is_not_an_error(state):
    ir, sched = check_text(f"""\
        diagram d
          a = {state}
          b = 2 * a + 1
        end
        """)
    assert {"a", "b"} <= set(ir.signals)
    names = [n.name for n in sched.order]
    assert names.index("a") < names.index("b")


def test_subsystem_without_feedthrough_makes_no_false_loop():
    # lag.y depends on lag.u only through a state; lag.z feeds through but is not fed back
    ir, sched = check_text("""\
        subsystem lag
          input u
          output y, z
          y = INT(u - y)
          z = 2 * u
        end
        diagram d
          a = lag(b)
          b = a.y + 1
          c = a.z
        end
        """)
    names = [n.name for n in sched.order]
    assert names.index("a.y") < names.index("b") < names.index("a.u") < names.index("a.z")


# ---------------------------------------------------------------------------- tables


def test_missing_table_file(tmp_path):
    blk = write(tmp_path / "d.blk", """\
        diagram d
          y = TAB1(1, file = "nosuch.csv")
        end
        """)
    err = only(errors_of(check_file, blk))
    assert_at(err, 2, 22, blk)
    assert_says(err, "not found", "nosuch.csv")


def test_table_file_with_non_numeric_cell(tmp_path):
    csv = write(tmp_path / "bad.csv", """\
        x,y
        0,1
        1,abc
        2,3
        """)
    blk = write(tmp_path / "d.blk", """\
        diagram d
          y = TAB1(1, file = "bad.csv")
        end
        """)
    err = only(errors_of(check_file, blk))
    assert_at(err, 3, 3, csv)  # in the CSV file: line 3, the cell 'abc'
    assert_says(err, "'abc'", "not a number")


def test_table_file_with_non_increasing_breakpoints(tmp_path):
    csv = write(tmp_path / "dec.csv", """\
        # a comment line
        x,y
        0,1
        2,2
        1,3
        """)
    blk = write(tmp_path / "d.blk", """\
        diagram d
          y = TAB1(1, file = "dec.csv")
        end
        """)
    err = only(errors_of(check_file, blk))
    assert_at(err, 5, 1, csv)  # the row of the breakpoint that does not increase
    assert_says(err, "strictly increasing", "1 follows 2")


def test_table_file_row_without_a_value(tmp_path):
    csv = write(tmp_path / "short.csv", """\
        0,1
        1,2
        2
        """)
    blk = write(tmp_path / "d.blk", """\
        diagram d
          y = TAB1(1, file = "short.csv")
        end
        """)
    err = only(errors_of(check_file, blk))
    assert_at(err, 3, 1, csv)
    assert_says(err, "expected 2 columns", "found 1")


def test_inline_breakpoints_not_increasing():
    err = one_error("""\
        diagram d
          y = TAB1(1, x = [0, 2, 1], y = [1, 2, 3])
        end
        """)
    assert_at(err, 2, 26)  # the element 1, which follows 2
    assert_says(err, "strictly increasing", "1 follows 2")


def test_inline_breakpoints_repeated():
    err = one_error("""\
        diagram d
          y = TAB1(1, x = [0, 1, 1], y = [1, 2, 3])
        end
        """)
    assert_at(err, 2, 26)
    assert_says(err, "strictly increasing")


def test_inline_x_and_y_of_different_lengths():
    err = one_error("""\
        diagram d
          y = TAB1(1, x = [0, 1, 2], y = [1, 2])
        end
        """)
    assert_at(err, 2, 34)  # the y list
    assert_says(err, "x has 3 breakpoints", "y has 2 values")


# ---------------------------------------------------------------------------- frame


@pytest.mark.parametrize("frame", ["0 s", "-1 ms", "0"])
def test_frame_not_positive(frame):
    err = one_error(f"""\
        diagram d
          frame {frame}
        end
        """)
    assert_at(err, 2, 9)
    assert_says(err, "frame must be a positive time")


# ---------------------------------------------------------------------------- parameter overrides


def test_unknown_override_name_in_check():
    err = one_error("""\
        diagram d
          param k = 1
        end
        """, nosuch=1)
    assert err.span is None  # it comes from the command line or API, not from the file
    assert_says(err, "unknown parameter 'nosuch'", "k")


def test_unknown_override_name_in_compile_file(tmp_path):
    blk = write(tmp_path / "d.blk", """\
        diagram d
          param kp = 1
        end
        """)
    err = only(errors_of(blockc.compile_file, blk, nosuch=1))
    assert err.span is None
    assert_says(err, "unknown parameter 'nosuch'", "kp")
    err = only(errors_of(blockc.compile_file, blk, kpp=1))
    assert_says(err, "unknown parameter 'kpp'", "did you mean 'kp'")


@pytest.mark.parametrize("value", ["abc", "1 foo", "1; import os"])
def test_malformed_override_value(tmp_path, value):
    blk = write(tmp_path / "d.blk", """\
        diagram d
          param k = 1
        end
        """)
    err = only(errors_of(blockc.compile_file, blk, k=value))
    assert err.span is None
    assert_says(err, "k")


def test_override_of_wrong_dimension(tmp_path):
    blk = write(tmp_path / "d.blk", """\
        diagram d
          param m = 1 kg
        end
        """)
    err = only(errors_of(blockc.compile_file, blk, m="2 s"))
    assert_at(err, 2, 9, blk)  # the parameter's definition
    assert_says(err, "m", "mass", "time")


# ---------------------------------------------------------------------------- files


def test_diagram_file_not_utf8(tmp_path):
    blk = tmp_path / "latin1.blk"
    blk.write_bytes(b"diagram d\n  x = 1 # caf\xe9\nend\n")
    err = only(errors_of(check_file, blk))
    assert_at(err, 2, 14, blk)
    assert_says(err, "not valid UTF-8", "0xe9")


def test_diagram_file_not_utf8_column_counts_characters(tmp_path):
    blk = tmp_path / "mixed.blk"
    # two 2-byte characters (é) before the bad byte: columns count characters, as elsewhere
    blk.write_bytes(b"diagram d\n  x = 1 # \xc3\xa9\xc3\xa9 \xff\nend\n")
    err = only(errors_of(check_file, blk))
    assert_at(err, 2, 14, blk)
    assert_says(err, "not valid UTF-8", "0xff")


def test_diagram_file_does_not_exist(tmp_path):
    missing = tmp_path / "nosuch.blk"
    err = only(errors_of(blockc.compile_file, missing))
    assert err.span is None
    assert_says(err, "not found", "nosuch.blk")


def test_imported_file_does_not_exist(tmp_path):
    blk = write(tmp_path / "d.blk", """\
        import "nosuch.blk"
        diagram d
          y = 1
        end
        """)
    err = only(errors_of(check_file, blk))
    assert_at(err, 1, 8, blk)  # the import's path
    assert_says(err, "not found", "nosuch.blk")


# ---------------------------------------------------------------------------- types


def test_condition_not_boolean():
    err = one_error("""\
        diagram d
          x = 1.0
          y = IF(x, 1, 2)
        end
        """)
    assert_at(err, 3, 10)
    assert_says(err, "IF", "'cond'", "boolean")


@pytest.mark.parametrize(("expr", "col"), [("x and true", 7), ("true and x", 16)])
def test_and_on_real_operand(expr, col):
    err = one_error(f"""\
        diagram d
          x = 1.0
          y = {expr}
        end
        """)
    assert_at(err, 3, col)  # the real operand
    assert_says(err, "'and'", "boolean")


# ---------------------------------------------------------------------------- constant arguments


def test_block_parameter_given_a_signal():
    err = one_error("""\
        diagram d
          u = TIME()
          x = 2 * u
          y = INT(u, ic = x)
        end
        """)
    assert_at(err, 4, 19)
    assert_says(err, "INT", "'ic'", "constant", "'x'", "signal")


def test_delay_of_zero_frames():
    err = one_error("""\
        diagram d
          u = TIME()
          y = DELAY(u, n = 0)
        end
        """)
    assert_at(err, 3, 20)
    assert_says(err, "DELAY", "'n'", "at least 1", "got 0")


def test_delay_of_fractional_frames():
    err = one_error("""\
        diagram d
          u = TIME()
          y = DELAY(u, n = 2.5)
        end
        """)
    assert_at(err, 3, 20)
    assert_says(err, "DELAY", "'n'", "whole number", "2.5")


# ---------------------------------------------------------------------------- the command line


def blockc_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, BLOCKC_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("BLOCKC_TRACEBACK", None)
    return subprocess.run([sys.executable, "-m", "blockc", *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)


_CARET = re.compile(r"^\s+\| ( *)\^+$")


def assert_cli_error(proc: subprocess.CompletedProcess, where: str, source: str | None,
                     *words: str) -> None:
    """Exit 1; stderr starts with `where: error:`, shows `source` with a caret under the column."""
    err = proc.stderr
    assert proc.returncode == 1, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert err.startswith(f"{where}: error:"), err
    for w in words:
        assert w in err, (w, err)
    if source is None:
        return
    lines = err.splitlines()
    assert source in lines[1], err
    m = _CARET.match(lines[2])
    assert m is not None, err
    col = int(where.rsplit(":", 1)[1])
    assert len(m.group(1)) == col - 1, err


def test_cli_unknown_signal(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          speed = 1
          y = sped + 1
        end
        """)
    proc = blockc_cli(tmp_path, "check", "d.blk")
    assert_cli_error(proc, "d.blk:3:7", "y = sped + 1", "unknown name 'sped'", "'speed'")


def test_cli_unclosed_parenthesis(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          x = INT((1 + 2)
          y = 3
        end
        """)
    proc = blockc_cli(tmp_path, "check", "d.blk")
    assert_cli_error(proc, "d.blk:3:3", "y = 3", "unexpected 'y'",
                     "d.blk:2:10: note:")


def test_cli_algebraic_loop_in_run(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          a = b + 1
          b = 2 * a
        end
        """)
    proc = blockc_cli(tmp_path, "run", "d.blk", "--duration", "1s")
    assert_cli_error(proc, "d.blk:2:3", "a = b + 1", "algebraic loop", "d.blk:3:3: note:")


def test_cli_unit_error_in_codegen(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          frame 10 kg
        end
        """)
    proc = blockc_cli(tmp_path, "codegen", "d.blk")
    assert_cli_error(proc, "d.blk:2:9", "frame 10 kg", "time", "mass")
    assert proc.stdout == ""


def test_cli_table_file_error_located_in_csv(tmp_path):
    write(tmp_path / "bad.csv", """\
        x,y
        0,1
        1,abc
        """)
    write(tmp_path / "d.blk", """\
        diagram d
          y = TAB1(1, file = "bad.csv")
        end
        """)
    proc = blockc_cli(tmp_path, "check", "d.blk")
    assert_cli_error(proc, "bad.csv:3:3", "1,abc", "'abc' is not a number")


def test_cli_delay_zero(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          u = TIME()
          y = DELAY(u, n = 0)
        end
        """)
    proc = blockc_cli(tmp_path, "check", "d.blk")
    assert_cli_error(proc, "d.blk:3:20", "y = DELAY(u, n = 0)", "at least 1")


def test_cli_not_utf8(tmp_path):
    (tmp_path / "d.blk").write_bytes(b"diagram d\n  x = 1 # caf\xe9\nend\n")
    proc = blockc_cli(tmp_path, "check", "d.blk")
    assert_cli_error(proc, "d.blk:2:14", None, "UTF-8")


def test_cli_file_does_not_exist(tmp_path):
    proc = blockc_cli(tmp_path, "check", "nosuch.blk")
    assert_cli_error(proc, "blockc", None, "not found", "nosuch.blk")


@pytest.mark.parametrize("command", ["check", "run"])
def test_cli_unknown_set_name(tmp_path, command):
    write(tmp_path / "d.blk", """\
        diagram d
          param k = 1
        end
        """)
    proc = blockc_cli(tmp_path, command, "d.blk", "--set", "nosuch=1")
    assert_cli_error(proc, "blockc", None, "unknown parameter 'nosuch'")


@pytest.mark.parametrize("item", ["nosuch", "k=", "=1"])
def test_cli_malformed_set(tmp_path, item):
    write(tmp_path / "d.blk", """\
        diagram d
          param k = 1
        end
        """)
    proc = blockc_cli(tmp_path, "check", "d.blk", "--set", item)
    assert_cli_error(proc, "blockc", None, "--set expects NAME=VALUE", f"'{item}'")


def test_cli_set_value_not_a_number(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          param k = 1
        end
        """)
    proc = blockc_cli(tmp_path, "check", "d.blk", "--set", "k=abc")
    assert_cli_error(proc, "blockc", None, "'abc'", "not a number")


@pytest.mark.parametrize("args", [["check", "d.blk", "--bogus"],
                                  ["run", "d.blk", "--method", "nosuch"],
                                  ["run", "d.blk", "--decimate", "two"],
                                  ["nosuch", "d.blk"]])
def test_cli_bad_option_exits_2(tmp_path, args):
    write(tmp_path / "d.blk", """\
        diagram d
          param k = 1
        end
        """)
    proc = blockc_cli(tmp_path, *args)
    assert proc.returncode == 2, proc.stderr
    assert "usage:" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_out_with_unknown_suffix(tmp_path):
    write(tmp_path / "d.blk", """\
        diagram d
          y = TIME()
        end
        """)
    proc = blockc_cli(tmp_path, "run", "d.blk", "--duration", "1ms", "--out", "file.txt")
    assert_cli_error(proc, "blockc", None, ".csv", ".npz", "file.txt")
    assert not (tmp_path / "file.txt").exists()


# ---------------------------------------------------------------------------- code injection

INJECTED = ("import os", "os.system")
EVIL = "x'); import os; os.system('echo pwned') #"
ALLOWED_IMPORTS = {"math", "numpy", "numba", "blockc.runtime.core", "blockc.runtime.tables",
                   "blockc.runtime.parts", "blockc.runtime.lanes",
                   "blockc.runtime.signals", "blockc.runtime.pipeline"}


def assert_clean_module(source: str) -> None:
    """The module's code imports only what blockc's runtime needs and names nothing injected;
    and none of the injected text is in the module at all, not even in a comment."""
    tree = pyast.parse(source)
    for node in pyast.walk(tree):
        if isinstance(node, pyast.Import):
            assert {a.name for a in node.names} <= ALLOWED_IMPORTS, pyast.dump(node)
        elif isinstance(node, pyast.ImportFrom):
            assert node.module in ALLOWED_IMPORTS, pyast.dump(node)
        elif isinstance(node, pyast.Name):
            assert node.id not in {"os", "__import__", "exec", "eval", "system"}, node.id
    for text in INJECTED:
        assert text not in source, [line for line in source.splitlines() if text in line]


def test_injection_through_a_string_with_a_quote_is_a_syntax_error():
    text = textwrap.dedent("""\
        diagram d
          y = TAB1(TIME(), file = "x\\"); import os #")
        end
        """)
    err = only(errors_of(blockc.compile_string, text, NAME))
    # a string has no escapes: it ends at the second quote, and ';' cannot follow
    assert_at(err, 2, 32)
    assert_says(err, "unexpected character ';'")


def test_injection_through_a_table_file_name(tmp_path):
    (tmp_path / f"{EVIL}.csv").write_text("0,0\n1,1\n", encoding="utf-8")
    blk = write(tmp_path / "d.blk", f"""\
        diagram d
          y = TAB1(TIME(), file = "{EVIL}.csv")
          log y
        end
        """)
    program = blockc.compile_file(blk)
    assert_clean_module(program.source)


def test_injection_through_a_missing_table_file_name():
    text = textwrap.dedent(f"""\
        diagram d
          y = TAB1(TIME(), file = "{EVIL}")
        end
        """)
    err = only(errors_of(blockc.compile_string, text, NAME))
    assert_at(err, 2, 27)
    assert_says(err, "not found")


def test_injection_through_the_diagram_file_path(tmp_path):
    blk = write(tmp_path / f"{EVIL}.blk", """\
        diagram d
          y = TIME()
          log y
        end
        """)
    program = blockc.compile_file(blk)
    assert_clean_module(program.source)


def test_injection_through_the_source_name():
    text = textwrap.dedent("""\
        diagram d
          y = TIME()
          log y
        end
        """)
    program = blockc.compile_string(text, "d.blk\nimport os\nos.system('echo pwned')")
    assert_clean_module(program.source)


def test_names_that_look_like_python_do_not_reach_the_code():
    text = textwrap.dedent("""\
        diagram os
          param system = 3
          __import__ = TIME()
          exec = system * __import__
          log exec
        end
        """)
    program = blockc.compile_string(text, NAME)
    tree = pyast.parse(program.source)
    names = {n.id for n in pyast.walk(tree) if isinstance(n, pyast.Name)}
    assert not names & {"os", "system", "__import__", "exec"}, names


@pytest.mark.parametrize(("line", "col", "words"), [
    ("  import os", 3, ["unexpected 'import'"]),  # an import belongs at the top of a file
    ("  y = __import__(\"os\")", 7, ["unknown block or function '__import__'"]),
    ("  y = 1 os", 9, ["unknown unit 'os'"]),
    ("  log \"import os\"", 7, ["log takes signal names"]),
])
def test_injection_attempts_in_the_diagram_fail_cleanly(line, col, words):
    text = f"diagram d\n{line}\nend\n"
    err = only(errors_of(blockc.compile_string, text, NAME))
    assert_at(err, 2, col)
    assert_says(err, *words)


def test_injection_through_log_and_method_options(tmp_path):
    blk = write(tmp_path / "d.blk", """\
        diagram d
          y = TIME()
        end
        """)
    err = only(errors_of(blockc.compile_file, blk, log=["y); import os #"]))
    assert_says(err, "unknown signal")
    err = only(errors_of(blockc.compile_file, blk, method="rk4; import os"))
    assert_says(err, "unknown method")


def test_list_argument_elements_are_dimension_checked():
    err = one_error("""\
        diagram d
          y = PROFILE(t = [0 s, 1 m], y = [0, 1])
        end
        """)
    assert_at(err, 2, 25)
    assert_says(err, "PROFILE", "'t' expects a time", "length")
