"""Files and text a user may hand over by mistake: each a located error, never Python's own
exception from deep inside a call, never a hang."""

from __future__ import annotations

import pytest

import blockc


def _check(path) -> blockc.BlockcError:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.check(path)
    return info.value


@pytest.mark.parametrize("line, where, message", [
    ('import "a\0b.blk"', "1:8", "the diagram file name 'a\\0b.blk' holds a NUL character"),
    ('import "/dev/zero"', "1:8", "diagram file /dev/zero is not a regular file (a device"),
    ('import "' + "a" * 300 + '.blk"', "1:8", "File name too long"),
])
def test_a_bad_import_is_located(tmp_path, line, where, message) -> None:
    path = tmp_path / "d.blk"
    path.write_bytes(f"{line}\ndiagram d\n  x = 1\n  log x\nend\n".encode())
    err = _check(path)
    assert str(err).startswith(f"{path}:{where}: "), str(err)
    assert message in str(err), str(err)
    assert "\0" not in err.render()  # the excerpt shows a NUL as '?', keeping the caret


def test_a_table_file_name_with_a_nul_is_located(tmp_path) -> None:
    path = tmp_path / "d.blk"
    path.write_bytes(b'diagram d\n  y = TAB1(1, file = "t\0.csv")\n  log y\nend\n')
    err = _check(path)
    assert str(err).startswith(f"{path}:2:22: the table file name 't\\0.csv' holds a NUL")


def test_a_utf16_file_is_named_as_such(tmp_path) -> None:
    path = tmp_path / "d.blk"
    path.write_bytes("diagram d\n  x = 1\n  log x\nend\n".encode("utf-16"))
    assert "is UTF-16 text: save it as UTF-8" in str(_check(path))


@pytest.mark.parametrize("text, where, message", [
    ("diagramd\n  x = 1\n  log x\nend\n", "1:1",
     "unexpected 'diagramd': 'diagram' is a keyword; put a space after it"),
    ("subsystemfoo\n  input u\nend\n", "1:1",
     "unexpected 'subsystemfoo': 'subsystem' is a keyword; put a space after it"),
    ("diagram d\n  x = y[/]\n  log x\nend\n", "2:9",
     "unexpected '/' in brackets; write name[*] for every instance"),
])
def test_syntax_mistakes_are_located(tmp_path, text, where, message) -> None:
    path = tmp_path / "d.blk"
    path.write_text(text)
    err = _check(path)
    assert str(err) == f"{path}:{where}: {message}" or str(err).startswith(
        f"{path}:{where}: {message}"), str(err)


def test_a_keyword_starting_a_longer_name_is_that_name(tmp_path) -> None:
    """`paramk`, `notx`, `endpoint` are names: only a keyword glued to a word is an error."""
    path = tmp_path / "d.blk"
    path.write_text("diagram d\n  paramk = 1\n  notx = paramk + 1\n  endpoint = notx\n"
                    "  log endpoint\nend\n")
    assert blockc.check(path).blocks == 3
