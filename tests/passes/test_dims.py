"""The dimension of every signal (blockc/passes/dims.py): inferred through every block, through
expressions, subsystems, for loops and tasks; each mismatch a located error with notes at the
places each side's dimension came from; `e as unit`; the `units` statement."""

from __future__ import annotations

import textwrap

import pytest

import blockc
from blockc.units import DIMENSIONLESS, parse_unit
from tests.test_errors import assert_at, assert_says, check_text, one_error

NAME = "t.blk"


def dims_of(body: str, strict: bool = True) -> dict:
    """Every signal's dimension, as a unit text, of a diagram made of `body`'s statements."""
    text = ("units strict\n" if strict else "") + "diagram d\n  frame 1 ms\n" + \
        textwrap.indent(textwrap.dedent(body), "  ") + "end\n"
    ir, _ = check_text(text)
    return ir.dims


def dim(unit: str):
    return DIMENSIONLESS if unit == "1" else parse_unit(unit)[1]


# ---------------------------------------------------------------------------- every block

SIGNALS = """\
    x = INT(2 m/s)
    v = INT(3 m/s^2)
    p = CONST(2 bar)
    c = x > 1 m
"""

BLOCKS = [
    ("LIMIT(x, 0 m, 1 m)", "m"),
    ("DEADBAND(x, -1 mm, 1 mm)", "m"),
    ("QUANT(p, 1 kPa)", "Pa"),
    ("CONST(3 N*m)", "N*m"),
    ("INT(p)", "Pa*s"),
    ("INT(v, ic = 1 m, lower = 0 m)", "m"),
    ("DINT(x)", "m*s"),
    ("LAG(p, tau = 1 s)", "Pa"),
    ("LAG(x, tau = 1 s, gain = 2 kg/m)", "kg"),
    ("LEADLAG(p, t_lead = 1 s, t_lag = 2 s)", "Pa"),
    ("TF2(x, wn = 10 rad/s, zeta = 0.5)", "m"),
    ("DERIV(x, tau = 1 ms)", "m/s"),
    ("HOLD(p)", "Pa"),
    ("DELAY(x, ic = 1 m)", "m"),
    ("MAVG(v, n = 4)", "m/s"),
    ("SH(p, c)", "Pa"),
    ("RATELIM(x, rise = 1 m/s, fall = 2 m/s)", "m"),
    ("DPI(x, kp = 2 N/m, ki = 1 N/m/s)", "N"),
    ("DPID(x, kp = 2 N/m, ki = 1 N/m/s, kd = 1 N*s/m, tf = 1 ms)", "N"),
    ("IF(c, x, 2 m)", "m"),
    ("SELECT(1, x, 1 m, 2 m)", "m"),
    ("HYST(x, on = 2 m, off = 1 m)", "1"),
    ("COUNT(c)", "1"),
    ("NOT(c)", "1"),
    ("TIMER(c, delay = 1 s)", "1"),
    ("TAB1(x, x = [0 m, 1 m], y = [0 K, 300 K])", "K"),
    ("TAB2(x, p, x = [0 m, 1 m], y = [0 bar, 1 bar], z = [[0 W, 1 W], [2 W, 3 W]])", "W"),
    ("TIME()", "s"),
    ("FRAME()", "1"),
    ("STEP(at = 1 s, to = 3 V)", "V"),
    ("RAMP(slope = 2 K/s, initial = 300 K)", "K"),
    ("SINE(amp = 2 N, freq = 1 Hz)", "N"),
    ("PULSE(period = 1 s, width = 0.5 s, amp = 1 A)", "A"),
    ("NOISE(kind = gaussian, sigma = 2 mbar, seed = 1)", "Pa"),
    ("PROFILE(t = [0 s, 1 s], y = [0 rpm, 100 rpm])", "rad/s"),
    ("ADC(ch = 0, scale = 2 bar/V)", "Pa"),
    ("DAC(p, ch = 0, scale = 1 bar/V)", "V"),
    ("p * x", "Pa*m"),
    ("x / v", "s"),
    ("x ^ 2", "m^2"),
    ("sqrt(x * x)", "m"),
    ("sin(x / 1 m)", "1"),
    ("atan2(x, 2 m)", "rad"),
    ("min(x, 1 m) + abs(x) + wrap(x, 0 m, 1 m)", "m"),
    ("-x", "m"),
]


@pytest.mark.parametrize(("call", "unit"), BLOCKS)
def test_every_block_gives_its_output_a_dimension(call: str, unit: str) -> None:
    dims = dims_of(SIGNALS + f"y = {call}\n")
    assert dims["y"] == dim(unit), f"{call}: {dims['y']}, expected {dim(unit)}"


def test_the_dimension_goes_through_feedback_subsystems_loops_and_tasks() -> None:
    text = textwrap.dedent("""\
        units strict
        subsystem mass
          input f
          output x
          param m = 2 kg
          v = INT(f / m)
          x = INT(v)
        end
        diagram d
          frame 1 ms
          e = 1 m - body.x              # feedback through the subsystem's two integrators
          body = mass(f = 20 N/m * e)
          for k in 0..2
            s[k] = body.x * k
          end
          total = sum(s[*])
          every 10 frames
            slow = HOLD(total)
          end
          on cross(body.x, 0.5 m)
            hit = TIME()
          end
        end
        """)
    ir, _ = check_text(text)
    assert ir.dims["body.v"] == dim("m/s")
    assert ir.dims["e"] == dim("m")
    assert ir.dims["s[1]"] == dim("m")
    assert ir.dims["total"] == dim("m") and ir.dims["slow"] == dim("m")
    assert ir.dims["hit"] == dim("s")


# ---------------------------------------------------------------------------- mismatches

def test_a_mismatch_names_both_sides_with_notes_where_they_came_from() -> None:
    err = one_error("""\
        diagram d
          r = STEP(at = 1 ms, to = 1 m)
          x = INT(2 m/s)
          e = r - x + 2 kg
        end
        """)
    assert_at(err, 4, 7)
    assert_says(err, "cannot add a length and a mass")
    places = [(n.span.line, n.span.col) for n in err.notes]
    assert (2, 28) in places, err.render()  # the left side: `1 m` in r's definition
    assert (4, 15) in places, err.render()  # the right side: `2 kg`
    assert "'r - x'" not in err.message


@pytest.mark.parametrize(("line", "col", "words"), [
    ("y = x + 1 kg", 7, "cannot add a length and a mass"),
    ("y = x > 2 s", 7, "cannot compare a length and a time"),
    ("y = LIMIT(x, 0 m, 5 s)", 21, "'u' is a length, but 'hi' is a time"),
    ("y = IF(x > 0 m, x, 2 kg)", 22, "IF: 'a' is a length, but 'b' is a mass"),
    ("y = INT(x, ic = 2 kg)", 19, "the integral of u is a quantity in m*s, but 'ic' is a mass"),
    ("y = TAB1(x, x = [0 s, 1 s], y = [0, 1])", 7, "'u' is a length, but the x list is a time"),
    ("y = x ^ 0.8", 7, "can only be raised to a whole, constant power"),
    ("y = sqrt(x)", 7, "sqrt() of a length"),
    ("y = sin(x)", 7, "sin() takes an angle or a number, not a length"),
    ("y = exp(x / 1 s)", 7, "exp() takes a number"),
    ("y = max(x, 1 kg)", 7, "cannot take the maximum of a length and a mass"),
    ("y = DAC(x, ch = 0, scale = 1 bar/V)", 7, "'value' is a length, but scale times volts"),
])
def test_each_kind_of_mismatch_is_a_located_error(line: str, col: int, words: str) -> None:
    err = one_error(f"diagram d\n  x = INT(1 m/s)\n  {line}\nend\n")
    assert_at(err, 3, col)
    assert_says(err, words)


def test_a_list_of_mixed_dimensions_is_an_error() -> None:
    err = one_error("diagram d\n  y = TAB1(TIME(), x = [0 s, 1 m], y = [0, 1])\nend\n")
    assert_says(err, "cannot mix a time and a length")


def test_a_constant_expression_is_checked_too() -> None:
    err = one_error("diagram d\n  param a = 1 s + 2 m\n  y = a\nend\n")
    assert_says(err, "cannot add a time and a length")


def test_radians_count_as_a_ratio() -> None:
    """A torque per rad/s times a speed is a torque (SI: the radian is dimensionless)."""
    dims = dims_of("w = INT(10 rad/s^2)\nt = 2 N*m*s * w + 1 N*m\n")
    assert dims["t"] is not None


# ---------------------------------------------------------------------------- bare numbers

def test_bare_numbers_are_free_without_units_strict() -> None:
    """Only what the diagram's units decide is checked: a gain without a unit, `x + 1`, a
    number in a product may be of any dimension (a diagram without units passes as before)."""
    dims = dims_of("""\
        param kp = 4
        x = INT(1 m/s)
        a = x + 1
        b = kp * x - 3
        t = sin(TIME())
    """, strict=False)
    assert dims["a"] == dim("m")
    assert dims["b"] is None and dims["t"] is None  # (sin's value: no unit was written)


def test_strict_numbers_are_dimensionless_but_zero_and_infinity() -> None:
    err = one_error("units strict\ndiagram d\n  x = INT(1 m/s)\n  y = x + 1\nend\n")
    assert_at(err, 4, 7)
    assert_says(err, "cannot add a length and a number")
    assert any("a number without a unit" in n.message for n in err.notes)
    dims = dims_of("x = INT(1 m/s, lower = 0)\ny = max(x, 0) + x * 2\n")
    assert dims["y"] == dim("m")


def test_a_strict_parameter_without_a_unit_is_dimensionless() -> None:
    err = one_error("units strict\ndiagram d\n  param k = 3\n  x = INT(1 m/s)\n  y = x - k\n"
                    "end\n")
    assert_at(err, 5, 7)
    assert any(n.span.line == 3 and "parameter 'k'" in n.message for n in err.notes)


def test_strict_is_a_property_of_the_file_that_writes_the_number(tmp_path) -> None:
    """A strict library can be used by a diagram that is not (and the other way round)."""
    (tmp_path / "lib.blk").write_text("units strict\nsubsystem s\n  input u\n  output y\n"
                                      "  y = u + 1\nend\n")
    (tmp_path / "top.blk").write_text('import "lib.blk"\ndiagram d\n  x = INT(1 m/s)\n'
                                      "  a = x + 1\n  b = s(u = x)\nend\n")
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_file(tmp_path / "top.blk")
    assert "lib.blk:5:7" in str(info.value.span) and "a length and a number" in info.value.message


def test_units_off_checks_nothing_in_its_file() -> None:
    ir, _ = check_text("units off\ndiagram d\n  x = INT(1 m/s)\n  y = x + 1 kg\nend\n")
    assert ir.dims["y"] is None


@pytest.mark.parametrize(("text", "line", "col", "words"), [
    ("units strikt\ndiagram d\nend\n", 1, 7, "units must be one of check, strict, off"),
    ("units strict\nunits off\ndiagram d\nend\n", 2, 7, "once"),
    ("diagram d\nend\nunits strict\n", 3, 7, "`units strict` goes above the file's imports"),
])
def test_a_bad_units_statement_is_a_located_error(text, line, col, words) -> None:
    err = one_error(text)
    assert_at(err, line, col)
    assert_says(err, words)


# ---------------------------------------------------------------------------- `as`

def test_as_states_the_unit_and_leaves_the_inside_unchecked() -> None:
    dims = dims_of("""\
        p = INT(1 bar/s)
        h = 3.26 * (p / 1000) ^ 0.8 * 2 as W/m^2/K
        q = h * 2 m^2 * 10 K
    """)
    assert dims["h"] == dim("W/m^2/K") and dims["q"] == dim("W")


def test_as_scales_by_the_units_factor_and_keeps_the_value() -> None:
    p = blockc.compile_string("diagram d\n  frame 1 ms\n  x = 3 + TIME() / 1 s\n"
                              "  a = x as W\n  k = x as kW\n  log x, a, k\nend\n")
    r = p.run(0.005)
    assert (r["a"] == r["x"]).all()  # times 1.0: the same bits
    assert (r["k"] == r["x"] * 1000.0).all()


def test_as_is_the_lowest_precedence_and_renders_back() -> None:
    from blockc.syntax import ast
    from blockc.syntax.parser import parse_text

    tree = parse_text("diagram d\n  y = 1 + 2 * 3 as m\nend\n", NAME)
    stated = tree.definitions[0].body[0].value
    assert isinstance(stated, ast.Stated) and stated.unit == "m"
    assert ast.render(stated) == "1 + 2 * 3 as m"
    twice = ast.BinOp(None, "*", stated, ast.Number(None, 2.0))
    assert ast.render(twice) == "(1 + 2 * 3 as m) * 2"


def test_an_unknown_unit_after_as_is_a_located_error() -> None:
    err = one_error("diagram d\n  y = 2 as furlong\nend\n")
    assert_at(err, 2, 12)
    assert_says(err, "furlong")


# ---------------------------------------------------------------------------- the shipped ones

@pytest.mark.parametrize("path", ["models/engine/engine4.blk", "controllers/engine_ctl.blk"])
def test_the_engine_and_the_controller_pass_strict_checking(path: str) -> None:
    """Both files (and what they import) say `units strict`, and compile so."""
    from blockc.syntax.loader import Loader
    from tests.conftest import ROOT

    loader = Loader()
    loader.load(ROOT / path)
    files = loader.scopes()
    assert len(files) >= 2 and all(f.source.units == "strict" for f in files)
    ir, _ = _strict(ROOT / path)  # every file strict: the same, if the statements say so
    unknown = [n for n, d in ir.dims.items() if d is None]
    assert len(unknown) < len(ir.dims) / 20, unknown[:20]  # nearly every signal is known


def _strict(path):
    from blockc.elab.elaborate import elaborate
    from blockc.passes.schedule import schedule
    from blockc.syntax.loader import Loader

    loader = Loader()
    ir = elaborate(loader.load(path), loader, {}, units="strict")
    return ir, schedule(ir)


# ---------------------------------------------------------------------------- found in review

def test_an_angular_speed_keeps_its_angle_through_a_sum_with_a_rate() -> None:
    """INT(10 Nm / J, ic = 800 rpm): 1/s from the integrand, rad/s from the initial value; the
    angle is kept, so the signal is an angular speed (shown in rpm, never in Hz)."""
    dims = dims_of("""\
        param J = 0.14 kg*m^2, n_idle = 800 rpm
        w = INT(10 N*m / J, ic = n_idle)
        T = 100 N*m + 0 * w
        P = T * w
    """, strict=False)
    assert dims["w"] == dim("rad/s")
    assert dims["P"] == dim("W*rad")


def test_a_constant_exponent_may_be_an_expression() -> None:
    dims = dims_of("param n = 2\nx = INT(1 m/s)\ny = x ^ (n + 1) + pow(x, 2 * n) / 1 m\n",
                   strict=False)
    assert dims["y"] == dim("m^3")


@pytest.mark.parametrize("line", ["y = 2 ^ x", "y = x ^ (1 m)", "y = pow(2, x)"])
def test_an_exponent_must_be_a_number(line: str) -> None:
    err = one_error(f"units strict\ndiagram d\n  x = INT(1 m/s)\n  {line}\nend\n")
    assert_says(err, "an exponent must be a number, not a length")


def test_a_strict_parameter_of_zero_is_zero_of_any_dimension() -> None:
    """A bound or an initial value of 0 agrees with anything; a switch of 0 (`on * flow`) is a
    number in a product, so the product keeps the flow's dimension."""
    ir, _ = check_text("units strict\ndiagram d\n  param x0 = 0, lo = 0, on = 0\n"
                       "  x = INT(1 m/s, ic = x0)\n  y = max(x, lo)\n  f = on * 3 g/s\nend\n")
    assert ir.dims["y"] == dim("m")
    assert ir.dims["f"] == dim("kg/s")


def test_a_block_called_inside_as_is_not_checked_either() -> None:
    ir, _ = check_text("diagram d\n  x = INT(1 kg/s)\n  h = LAG(1 m + x, 1 ms) as W\nend\n")
    assert ir.dims["h"] == dim("W")


def test_an_argument_left_to_its_default_is_a_neutral_number() -> None:
    """LAG's default gain (1) is a number, so the lag of a pressure is a pressure, also where
    bare numbers are free; a bare gain the user writes may still be of any dimension."""
    ir, _ = check_text("diagram d\n  y = LAG(1 bar, 1 ms)\n  g = LAG(1 bar, 1 ms, gain = 2)\n"
                       "end\n")
    assert ir.dims["y"] == dim("Pa") and ir.dims["g"] is None
    err = one_error("diagram d\n  y = LAG(1 bar, 1 ms)\n  z = y + 1 m\nend\n")
    assert_says(err, "cannot add a pressure and a length")
