"""The A2L file of a compiled diagram (blockc/xcp/a2l.py) in its XCP memory map
(blockc/xcp/memory.py), read by two independent tools: `a2ltool --check` finds no problem, and
pya2ldb (pyxcp's A2L database) reads every parameter and signal back at its address, with its
unit and conversion, and the EPK that names the compile."""

from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import pytest

import blockc
import blockc.cli.main
from blockc.program import listing
from blockc.xcp import memory_map, write_a2l
from blockc.xcp.memory import PARAMS_BASE, SIGNALS_BASE, MapMemory
from blockc.xcp.protocol import ERR_WRITE_PROTECTED, XcpRefusal

DIAGRAM = """\
subsystem lagged
  input u
  output y
  param tau = 20 ms
  y = LAG(u, tau)
end

diagram live
  frame 1 ms
  param speed = 1500 rpm
  param p_set = 50e5 Pa in bar
  param n = 3
  for k in 0..2
    s[k] = lagged(u = speed * (k + 1))
  end
  w = s[2].y
  fast = w > 2000 rpm
  taps = DELAY(w, n = n)
  log w in rpm, fast
end
"""


@pytest.fixture(scope="module")
def diagram(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("a2l") / "live.blk"
    path.write_text(DIAGRAM)
    return path


@pytest.fixture(scope="module")
def a2l(diagram) -> Path:
    out = diagram.with_suffix(".a2l")
    assert blockc.cli.main.main(["a2l", str(diagram), "-o", str(out)]) == 0
    return out


def test_a2ltool_finds_no_problem(a2l) -> None:
    tool = shutil.which("a2ltool")
    assert tool is not None, "a2ltool (the test extra) is not installed"
    done = subprocess.run([tool, "--check", str(a2l)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert "No problems found" in done.stdout, done.stdout + done.stderr


def test_pya2ldb_reads_every_item_at_its_address_with_its_unit(a2l, diagram) -> None:
    import gc

    session = None
    try:
        session = _pya2ldb_reads_every_item(a2l, diagram)
    finally:
        # pya2ldb's database and session hold each other: left to the cyclic collector, they
        # were freed in whatever thread ran it next (a later test's), where SQLite refused to
        # close from another thread and the ast module, mid-parse, lost count of its depth
        del session
        gc.collect()


def _pya2ldb_reads_every_item(a2l, diagram):
    from pya2l import import_a2l, model

    session = import_a2l(str(a2l), in_memory=True, progress_bar=False)
    front = listing(diagram, live=True)  # (the served kernel's: `blockc a2l` describes it)
    mm = memory_map(front.ir, front.generated, front.sorted().types)
    methods = {c.name: c for c in session.query(model.CompuMethod).all()}
    params = {c.name: c for c in session.query(model.Characteristic).all()}
    signals = {m.name: m for m in session.query(model.Measurement).all()}
    assert list(params) == [p.name for p in mm.params]
    assert list(signals) == [s.name for s in mm.signals]
    assert {"speed", "p_set", "n", "s[0].tau", "s[2].tau"} <= set(params)
    assert {"w", "fast", "s[1].y", "taps"} <= set(signals)
    for p in mm.params:
        c = params[p.name]
        assert c.address == p.address and c.type == "VALUE"
        assert bool(c.read_only) == (not p.writable), p.name
        assert methods[c.conversion].unit == p.unit
    for s in mm.signals:
        m = signals[s.name]
        assert m.ecu_address.address == s.address and m.datatype == "FLOAT64_IEEE"
        assert methods[m.conversion].unit == s.unit
    # the units the diagram shows: rpm (a factor 60 / 2 pi of the SI rad/s), bar (1e-5 Pa)
    assert params["speed"].address == PARAMS_BASE and signals["w"].ecu_address.address >= \
        SIGNALS_BASE
    for name, unit, a in (("speed", "rpm", 60 / (2 * 3.141592653589793)),
                          ("p_set", "bar", 1e-5)):
        cm = methods[params[name].conversion]
        assert (cm.unit, cm.conversionType) == (unit, "LINEAR")
        assert cm.coeffs_linear.a == pytest.approx(a, rel=1e-15) and cm.coeffs_linear.b == 0
    assert methods[signals["w"].conversion].unit == "rpm"
    assert not mm.params[[p.name for p in mm.params].index("n")].writable  # (structural)
    assert (signals["fast"].lowerLimit, signals["fast"].upperLimit) == (0.0, 1.0)
    epk = session.query(model.ModPar).first().epk.identifier
    assert epk == mm.epk and epk.startswith("blockc live ")
    return session


def test_the_map_finds_each_item_by_its_address(diagram) -> None:
    front = listing(diagram)
    mm = memory_map(front.ir, front.generated, front.sorted().types)
    for item in (*mm.params, *mm.signals):
        assert mm.find(item.address) is item
    assert mm.find(PARAMS_BASE + 4) is None  # (inside a value)
    assert mm.find(SIGNALS_BASE + 8 * len(mm.signals)) is None
    assert mm.find(0x0F00_0000) is None


def _position(text: str, statement: str, name: str) -> tuple[int, int]:
    """Where `name` is in the line of `text` that starts with `statement` (1-based)."""
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith(statement):
            return number, line.index(name) + 1
    raise AssertionError(statement)


def test_each_item_says_where_the_diagram_declares_it(diagram, a2l) -> None:
    text = a2l.read_text()
    line, col = _position(DIAGRAM, "param p_set", "p_set")
    assert f'/begin CHARACTERISTIC p_set "parameter at {diagram}:{line}:{col}"' in text
    line, col = _position(DIAGRAM, "w = s[2].y", "w")
    assert f'/begin MEASUREMENT w "EXPR at {diagram}:{line}:{col}"' in text


def test_the_epk_names_the_compiled_code(diagram, tmp_path) -> None:
    """A tool tells a stale A2L by its EPK: the same diagram gives the same one, another
    compile (one literal changed) another."""
    def epk(path: Path) -> str:
        front = listing(path)
        return memory_map(front.ir, front.generated, front.sorted().types).epk

    again = tmp_path / "live.blk"
    again.write_text(DIAGRAM)
    edited = tmp_path / "edited" / "live.blk"
    edited.parent.mkdir()
    edited.write_text(DIAGRAM.replace("w > 2000 rpm", "w > 2100 rpm"))
    assert epk(again) == epk(diagram)
    assert epk(edited) != epk(diagram) and epk(edited).startswith("blockc live ")


def test_a_program_and_the_front_half_give_the_same_a2l(diagram) -> None:
    """A served program's A2L is the front half's (`blockc a2l`'s), whether it was compiled
    to be served or its served twin was made when a live run asked for it; a program
    compiled without the sampling code is another compile, with another EPK."""
    def a2l_of(program) -> str:
        return write_a2l(memory_map(program.ir, program.generated, program.schedule.types),
                         program.events, program.frame)

    front = listing(diagram, live=True)
    described = write_a2l(memory_map(front.ir, front.generated, front.sorted().types),
                          front.generated.events, front.ir.frame)
    plain = blockc.compile_file(diagram)
    served = blockc.compile_file(diagram, live=True)
    assert a2l_of(served) == described
    assert plain.for_live() is plain.for_live() and a2l_of(plain.for_live()) == described
    assert a2l_of(plain) != described and "DQ[" not in plain.source and "DQ[" in served.source


def test_a_file_that_cannot_be_written_is_one_message(diagram, tmp_path, capsys) -> None:
    assert blockc.cli.main.main(["a2l", str(diagram), "-o",
                                 str(tmp_path / "no" / "such" / "x.a2l")]) == 1
    said = capsys.readouterr().err
    assert "cannot write" in said and "Traceback" not in said


def test_a_bad_diagram_is_a_located_error(tmp_path, capsys) -> None:
    path = tmp_path / "bad.blk"
    path.write_text("diagram bad\n  frame 1 ms\n  y = nope + 1\nend\n")
    assert blockc.cli.main.main(["a2l", str(path)]) == 1
    said = capsys.readouterr().err
    assert f"{path}:3:7" in said and "Traceback" not in said


def test_a_scenario_is_refused_with_a_message(tmp_path, capsys) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("name: s\nplant: p.blk\ncontroller: c.blk\n")
    assert blockc.cli.main.main(["a2l", str(path)]) == 1
    said = capsys.readouterr().err
    assert "blockc a2l describes one diagram (.blk)" in said and "Traceback" not in said


def test_an_fmus_parameters_and_outputs_are_in_the_a2l(tmp_path) -> None:
    """An FMU's parameters are the diagram's (`g.T`), its outputs signals (`g.y`); the nodes
    that only order its calls (`g.(inputs)`) are not named signals and are left out."""
    from tests.fmus.build import build

    lag = build("lag2", tmp_path)
    path = tmp_path / "d.blk"
    path.write_text(f'diagram d\n  frame 1 ms\n  g = FMU("{lag}", "model exchange", u = 1)\n'
                    '  y = g.y\nend\n')
    front = listing(path)
    mm = memory_map(front.ir, front.generated, front.sorted().types)
    assert [p.name for p in mm.params] == ["g.T", "g.y0"]
    assert not any(p.writable for p in mm.params)  # (the FMU took them: fixed while running)
    assert {"g.y", "g.e", "y"} <= {s.name for s in mm.signals}
    assert not any("(" in s.name for s in mm.signals)
    out = tmp_path / "d.a2l"
    out.write_text(write_a2l(mm, front.generated.events, front.ir.frame))
    assert out.read_text().count("READ_ONLY") == 2
    staged: list = []  # (a master's write of one is refused as the A2L says: write-protected)
    memory = MapMemory(mm, "", lambda: {"g.T": 0.05, "g.y0": 0.0}, dict, staged.append)
    with pytest.raises(XcpRefusal) as refused:
        memory.write(PARAMS_BASE, struct.pack("<d", 0.1))
    assert refused.value.code == ERR_WRITE_PROTECTED and staged == []
    done = subprocess.run([shutil.which("a2ltool") or "a2ltool", "--check", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert "No problems found" in done.stdout, done.stdout + done.stderr


def test_the_xcp_section_parses_by_the_files_own_grammar(a2l, tmp_path) -> None:
    """a2ltool keeps an IF_DATA block only if it parses by the file's A2ML: the server's does,
    and a block the grammar does not allow (a timestamp size XCP has not) does not."""
    tool = shutil.which("a2ltool") or "a2ltool"

    def kept(path: Path) -> bool:
        out = tmp_path / f"{path.stem}.clean.a2l"
        subprocess.run([tool, str(path), "--ifdata-cleanup", "-o", str(out)], check=True,
                       capture_output=True, timeout=60)
        return "/begin IF_DATA XCP" in out.read_text()

    text = a2l.read_text()
    assert "/begin A2ML" in text and "SIZE_DWORD UNIT_1US" in text
    bad = tmp_path / "bad.a2l"
    bad.write_text(text.replace("SIZE_DWORD UNIT_1US", "SIZE_QWORD UNIT_1US"))
    assert kept(a2l) and not kept(bad)
    shown = subprocess.run([tool, str(a2l), "--show-xcp"], capture_output=True, text=True,
                           timeout=60).stdout
    assert "XCP on UDP/IP" in shown and "address: 127.0.0.1" in shown and "port: 5555" in shown


def test_the_a2l_read_back_is_the_memory_map(diagram, a2l) -> None:
    """What `blockc console --attach` knows of a run is what its A2L says: read back, every
    item has its name, address, unit, factor (to a rounding: the file has 1/factor) and
    writability; the EPK; each event with its cycle, the frame the first."""
    from blockc.xcp.a2l_read import read_a2l

    front = listing(diagram, live=True)
    mm = memory_map(front.ir, front.generated, front.sorted().types)
    back = read_a2l(a2l.read_text())
    assert back.map.name == "live" and back.map.epk == mm.epk
    for ours, read in ((mm.params, back.map.params), (mm.signals, back.map.signals)):
        assert [(i.name, i.address, i.unit, i.writable) for i in read] == \
            [(i.name, i.address, i.unit, i.writable) for i in ours]
        assert [i.factor for i in read] == pytest.approx([i.factor for i in ours], rel=1e-15)
    assert {i.unit for i in back.map.params} >= {"rpm", "bar", "ms"}
    assert back.frame == 0.001 and back.events[0].name == "frame"
    assert [e.number for e in back.events] == list(range(len(front.generated.events)))


@pytest.mark.parametrize(("change", "said"), [
    (lambda t: t.replace("/begin MODULE", "/begin MODULX").replace("/end MODULE", "/end MODULX"),
     "the A2L has no MODULE"),
    (lambda t: t.replace("LINEAR", "RAT_FUNC", 1), "only IDENTICAL and LINEAR are read"),
    (lambda t: t.replace("COEFFS_LINEAR ", "COEFFS_LINEAR nine ", 1),
     "the A2L has 'nine' where a number belongs"),
])
def test_an_a2l_the_reader_cannot_take_is_one_message(a2l, change, said) -> None:
    from blockc.xcp.a2l_read import read_a2l

    with pytest.raises(blockc.BlockcError, match=said):
        read_a2l(change(a2l.read_text()))


def test_a_damaged_a2l_is_read_or_refused_with_a_message(a2l) -> None:
    """Tokens of a real A2L deleted, replaced (numbers out of range, stray quotes and block
    ends) or inserted, and the file cut anywhere: each is read or refused as a BlockcError,
    never another exception (which would be an internal error of `console --attach`)."""
    import random

    from blockc.xcp.a2l_read import read_a2l

    text = a2l.read_text()
    tokens = text.split()
    rng = random.Random(19)
    damaged = [text[:n] for n in range(0, len(text), 211)]
    for _ in range(1500):
        t = list(tokens)
        for _ in range(rng.randint(1, 4)):
            j, op = rng.randrange(len(t)), rng.random()
            if op < 0.4:
                del t[j]
            elif op < 0.7:
                t[j] = rng.choice(["nan", "1e400", "-1", "-inf", "0x", '"', "/end", "/begin", "x"])
            else:
                t.insert(j, rng.choice(["/begin", "/end", "MEASUREMENT", "EVENT", "1e400"]))
        damaged.append(" ".join(t))
    refused = 0
    for case in damaged:
        try:
            read_a2l(case)
        except blockc.BlockcError:
            refused += 1
    assert refused > 100  # (and every other case was read)
