"""Deep and long input: a generated diagram far deeper or longer than a hand-written one runs
(the front end retries on a deep stack, the generator hoists deep expressions); past a limit of
docs/language.md, "Limits", a located error, checked as the diagram grows. Never Python's
RecursionError, never a check that runs for minutes."""

from __future__ import annotations

from pathlib import Path

import pytest

import blockc
from blockc.limits import (
    MAX_BLOCKS,
    MAX_NESTING,
    MAX_OPERATORS,
    MAX_SUBSYSTEM_DEPTH,
    LimitError,
)
from blockc.scenario.load import load as load_scenario


def _write(tmp_path: Path, text: str, name: str = "d.blk") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(path: Path) -> blockc.BlockcError:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.check(path)
    return info.value


def test_a_sum_of_600_products_runs_and_adds_left_to_right(tmp_path) -> None:
    terms = " + ".join(f"{k}*u" for k in range(1, 601))
    path = _write(tmp_path, f"diagram d\n  u = CONST(0.01)\n  x = {terms}\n  log x\nend\n")
    expected = 0.0
    for k in range(1, 601):  # the language's order: a + b + c is (a + b) + c
        expected = expected + k * 0.01
    log = blockc.compile_file(path).run(0.0002)
    assert log["x"][-1] == expected


def test_400_nested_abs_runs(tmp_path) -> None:
    inner = "u - 5"
    for _ in range(400):
        inner = f"abs({inner})"
    path = _write(tmp_path, f"diagram d\n  u = CONST(2)\n  x = -{inner}\n  log x\nend\n")
    assert blockc.compile_file(path).run(0.0002)["x"][-1] == -3.0


def test_400_nested_ifs_are_400_blocks(tmp_path) -> None:
    inner = "u"
    for k in range(400):
        inner = f"IF(u > {k}, {inner}, {k})"
    path = _write(tmp_path, f"diagram d\n  u = CONST(2)\n  x = {inner}\n  log x\nend\n")
    assert blockc.check(path).blocks == 401


def test_a_list_nested_400_deep_is_located_as_a_misplaced_list(tmp_path) -> None:
    path = _write(tmp_path, "diagram d\n  x = " + "[" * 400 + "1" + "]" * 400 + "\n  log x\nend\n")
    err = _error(path)
    assert str(err).startswith(f"{path}:2:7: "), str(err)
    assert "a list is only allowed as a block argument" in err.message


def test_brackets_nested_past_the_limit_are_located_at_the_first_too_many(tmp_path) -> None:
    depth = MAX_NESTING + 100
    path = _write(tmp_path, "diagram d\n  x = " + "(" * depth + "1" + ")" * depth + "\n"
                            "  log x\nend\n")
    err = _error(path)
    assert isinstance(err, LimitError)
    assert str(err) == (f"{path}:2:{7 + MAX_NESTING}: brackets nest at most {MAX_NESTING} deep "
                        f"(docs/language.md, \"Limits\")")


def test_a_statement_with_too_many_operators_is_located_at_the_first_too_many(tmp_path) -> None:
    path = _write(tmp_path, "diagram d\n  x = " + " + ".join(["1"] * (MAX_OPERATORS + 2)) +
                  "\n  log x\nend\n")
    err = _error(path)
    column = 7 + len("1 + ") * MAX_OPERATORS + 2  # the operator after the limit's last one
    assert str(err).startswith(f"{path}:2:{column}: a statement has at most {MAX_OPERATORS} "
                               "operators"), str(err)[:200]


def test_a_chain_of_1000_parameters_each_from_the_last(tmp_path) -> None:
    params = "\n".join(f"  param p{k} = p{k - 1} + 1" for k in range(1, 1001))
    path = _write(tmp_path, f"diagram d\n  param p0 = 0\n{params}\n  x = CONST(p1000)\n"
                            "  log x\nend\n")
    assert blockc.check(path).params == 1001
    assert blockc.compile_file(path).run(0.0002)["x"][-1] == 1000.0


def _nested(depth: int) -> str:
    subs = ["subsystem s0\n  input u\n  output y\n  y = 2*u\nend\n"]
    subs += [f"subsystem s{k}\n  input u\n  output y\n  y = s{k - 1}(u)\nend\n"
             for k in range(1, depth)]
    return "".join(subs) + f"diagram top\n  u = CONST(1)\n  x = s{depth - 1}(u)\n  log x\nend\n"


def test_1100_subsystems_each_instantiating_the_next(tmp_path) -> None:
    result = blockc.check(_write(tmp_path, _nested(1100)))
    assert result.blocks == 2 * 1100 + 1  # the CONST, and each instance's input and output


def test_subsystems_nested_past_the_limit_name_the_chain(tmp_path) -> None:
    depth = MAX_SUBSYSTEM_DEPTH + 100
    path = _write(tmp_path, _nested(depth))
    err = _error(path)
    assert isinstance(err, LimitError)
    # located at the call that goes one level too deep: of s(deepest), on the fourth line of
    # s(deepest + 1), whose text begins on line 5 k + 1
    deepest = depth - MAX_SUBSYSTEM_DEPTH - 1
    line = 5 * (deepest + 1) + 4
    assert str(err).startswith(f"{path}:{line}:7: subsystems nest at most "
                               f"{MAX_SUBSYSTEM_DEPTH} deep"), str(err)
    assert f"top -> s{depth - 1} -> s{depth - 2} -> s{depth - 3} -> ... (" in err.message
    assert err.message.endswith(f"-> s{deepest + 1} -> s{deepest}")


def test_exponential_elaboration_stops_at_the_block_limit_naming_the_chain(tmp_path) -> None:
    """22 levels of a subsystem instantiating the previous one twice is four million blocks: the
    check stops as the diagram passes the limit, not after building it."""
    subs = ["subsystem s0\n  input u\n  output y\n  y = 2*u\nend\n"]
    subs += [f"subsystem s{k}\n  input u\n  output y\n  a = s{k - 1}(u)\n  b = s{k - 1}(u)\n"
             f"  y = a + b\nend\n" for k in range(1, 22)]
    path = _write(tmp_path, "".join(subs) + "diagram top\n  u = CONST(1)\n  x = s21(u)\n"
                                            "  log x\nend\n")
    err = _error(path)
    assert isinstance(err, LimitError)
    assert f"the diagram elaborates to more than {MAX_BLOCKS} blocks" in err.message
    assert "here in top -> s21 -> s20 -> s19 -> ... (" in err.message
    assert err.span.file == str(path)
    assert [note.message for note in err.notes] == [
        "s2 is instantiated here", "s1 is instantiated here", "s0 is instantiated here"]


def test_a_table_file_nested_too_deeply_is_located(tmp_path) -> None:
    _write(tmp_path, "x: " + "[" * 5000 + "]" * 5000 + "\n", "t.yaml")
    path = _write(tmp_path, 'diagram d\n  y = TAB1(1, file = "t.yaml")\n  log y\nend\n')
    err = _error(path)
    assert str(err).startswith(f"{path}:2:22: table file "), str(err)
    assert "nests too deeply" in err.message


def test_a_scenario_nested_too_deeply_is_located(tmp_path) -> None:
    path = _write(tmp_path, "diagram: x.blk\nlog: " + "[" * 5000 + "]" * 5000 + "\n", "s.yaml")
    with pytest.raises(blockc.BlockcError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}:1:1: scenario {path} nests too deeply")
