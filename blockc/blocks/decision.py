"""Decision processor: selection, logic on conditions, and the stateful switching elements.

The stateless blocks (IF, SELECT, AND, OR, XOR, NOT) are like expressions: evaluated wherever
their inputs are, including the stages of a Runge-Kutta step when they lie on the continuous path.

The stateful blocks (HYST, LATCH, EDGE, COUNT, TIMER, SH) are discrete elements of the frame, as
on the processor: each updates its state once per frame (once per run of its task), and its
output is a sample held over the frame (`sampled`), never re-evaluated at integration stages.
Their output at t_k reflects the inputs at t_k (every port is feedthrough): `emit_output`
computes it from (state, inputs) and `emit_update` stores the new state. So a feedback loop
through one of them needs a DELAY, as any algebraic loop does. Their states are booleans and
frame counts, which cannot become non-finite: only SH's held value is checked.
"""

from __future__ import annotations

from ..errors import BlockcError
from ..ir import BOOL, REAL, Node
from ..ir.dims import D, DimQuery, dimensionless
from ..units import TIME
from .base import Block, EmitContext, StateSpec, choice, param, port

__all__ = ["If", "Select", "And", "Or", "Xor", "Not", "Hyst", "Latch", "Edge", "Count", "Timer",
           "SampleHold"]

# Switching times that are a whole number of frames are compared with a tolerance of a
# millionth of a step, as STEP does (t_k = k*h is rounded: 3*0.1 is not 0.3 in binary).
_EPS_STEPS = 1e-6


def _given(node: Node, name: str) -> bool:
    """Whether the call gave this argument (optional inputs left out are not emitted)."""
    return name in node.arg_spans


def _check_bool_ic(block: Block, node: Node, values: dict[str, float], name: str = "ic") -> None:
    if values[name] not in (0.0, 1.0):
        raise block.fail(node, name, f"{name} is the initial output: true or false (or 1 or 0), "
                                     f"got {values[name]:g}")


def _bool_par(c: EmitContext, name: str) -> str:
    """A true/false parameter as a condition (parameters reach the kernel as numbers)."""
    return f"{c.par(name)} != 0.0"


def _branch_type(block: str, node: Node, types: list[str]) -> str:
    """The common type of alternative values: bool if all are bool, else real."""
    if all(t == BOOL for t in types):
        return BOOL
    if all(t in (BOOL, REAL) for t in types):
        return REAL
    raise BlockcError(f"{block}: inputs have types {', '.join(sorted(set(types)))}", node.span)


class If(Block):
    name = "IF"
    family = "decision"
    summary = "select: y = a if cond else b"
    args = (
        port("cond", "condition (boolean)", type=BOOL),
        port("a", "value when cond is true", type="any"),
        port("b", "value when cond is false", type="any"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('a', 'b')

    def out_type(self, node: Node, in_types: dict[str, str]) -> str:
        a, b = in_types["a"], in_types["b"]
        if a == b:
            return a
        if BOOL in (a, b) and REAL in (a, b):
            return REAL
        raise BlockcError(f"IF: branches have types {a} and {b}", node.span)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.inp('a')} if {c.inp('cond')} else {c.inp('b')}"]


_N_SELECT = 8


class Select(Block):
    name = "SELECT"
    family = "decision"
    summary = "multi-way select: y = u<j>, j = index rounded to a whole number, within 0..n-1"
    details = (
        "A multiplexer of 2 to 8 inputs `u0` .. `u7`, given in order. The index is a real "
        "signal, rounded to the nearest whole number (halves up: 0.5 selects `u1`), so an "
        "index computed in floating point (2.9999999) still selects the input it means; an "
        "index below 0 selects `u0`, one beyond the last input selects the last. A nan index "
        "gives nan (false when every input is a condition, which cannot hold a nan). A "
        "condition used as the index selects `u1` when true and `u0` when false (the reverse "
        "of IF's order). The output is bool when every input is bool, else real.")
    args = (
        port("index", "which input, counted from 0 (rounded to the nearest whole number)"),
        port("u0", "value for index 0", type="any"),
        port("u1", "value for index 1", type="any"),
        # Optional inputs left out are not part of the select (the 0 default is never used).
        *(port(f"u{i}", f"value for index {i} (leave out for fewer inputs)", type="any",
               default=0.0) for i in range(2, _N_SELECT)),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree(*self._inputs(node))

    @staticmethod
    def _inputs(node: Node) -> list[str]:
        return [f"u{i}" for i in range(_N_SELECT) if i < 2 or _given(node, f"u{i}")]

    def check(self, node: Node) -> None:
        given = self._inputs(node)
        for i, name in enumerate(given):
            if name != f"u{i}":
                raise self.fail(node, name, f"inputs are numbered from u0 without gaps: "
                                            f"{name} is given but u{i} is not")

    def out_type(self, node: Node, in_types: dict[str, str]) -> str:
        return _branch_type("SELECT", node, [in_types[p] for p in self._inputs(node)])

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        ins = self._inputs(node)
        i = c.local("i")  # the index, evaluated once
        nan = "False" if node.out_type == BOOL else "math.nan"
        lines = [f"{i} = {c.inp('index')}", f"if {i} != {i}:", f"    {c.out} = {nan}"]
        for j, p in enumerate(ins[:-1]):
            lines += [f"elif {i} < {j + 0.5!r}:", f"    {c.out} = {c.inp(p)}"]
        lines += ["else:", f"    {c.out} = {c.inp(ins[-1])}"]
        return lines


class _Logic(Block):
    """AND, OR, XOR of 2 to 4 conditions: a, b and the optional c, d."""

    family = "decision"
    output_type = BOOL
    op: str

    def _operands(self, node: Node, c: EmitContext) -> list[str]:
        return [f"({c.inp(p)})" for p in "abcd" if p in "ab" or _given(node, p)]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        ops = self._operands(node, c)
        code = ops[0]
        for x in ops[1:]:  # parenthesized left to right: `a != b != c` would be a chain
            code = f"({code} {self.op} {x})"
        return [f"{c.out} = {code}"]


def _logic_args(neutral: bool) -> tuple:
    return (
        port("a", "first condition", type=BOOL),
        port("b", "second condition", type=BOOL),
        port("c", "third condition (optional)", type=BOOL, default=neutral),
        port("d", "fourth condition (optional)", type=BOOL, default=neutral),
    )


class And(_Logic):
    name = "AND"
    summary = "logical and of 2 to 4 conditions: y = a and b [and c [and d]]"
    details = "The same as the `and` operator, for diagrams written block by block."
    args = _logic_args(True)
    op = "and"


class Or(_Logic):
    name = "OR"
    summary = "logical or of 2 to 4 conditions: y = a or b [or c [or d]]"
    details = "The same as the `or` operator, for diagrams written block by block."
    args = _logic_args(False)
    op = "or"


class Xor(_Logic):
    name = "XOR"
    summary = "exclusive or of 2 to 4 conditions: true when an odd number of them is true"
    details = ("With two inputs, true when exactly one is true; with more, the parity (true "
               "when an odd number of the inputs is true), as chained two-input XOR gates give.")
    args = _logic_args(False)
    op = "!="  # on booleans, != is exclusive or; chained left to right it is the parity


class Not(Block):
    name = "NOT"
    family = "decision"
    summary = "logical not: y = not u"
    details = "The same as the `not` operator, for diagrams written block by block."
    output_type = BOOL
    args = (port("u", "the condition", type=BOOL),)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = not ({c.inp('u')})"]


class Hyst(Block):
    name = "HYST"
    family = "decision"
    summary = "relay with hysteresis: on when u >= on, off when u <= off, else unchanged"
    details = (
        "y[k] = true if u[k] >= on, false if u[k] <= off, else y[k-1], with y[-1] = ic. The "
        "levels must satisfy on > off (checked whenever the parameters change), so the two "
        "conditions never hold at once. The output at t_k reflects the input at t_k (u is "
        "feedthrough); the state is the output of the previous frame. A nan input satisfies "
        "neither condition and leaves the output unchanged.")
    sampled = True
    output_type = BOOL
    args = (
        port("u", "input"),
        param("on", doc="switch-on level: the output turns true when u >= on"),
        param("off", doc="switch-off level: the output turns false when u <= off (below on)"),
        param("ic", False, "output before the input first reaches a level (true or false)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree('u', 'on', 'off')
        return dimensionless()

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("q", "disc", "relay state", "b1")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        on, off = values["on"], values["off"]
        if not on > off:
            raise self.fail(node, "on", f"the on level ({on:g}) must be above the off level "
                                        f"({off:g})")
        _check_bool_ic(self, node, values)

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('q')} = {_bool_par(c, 'ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        u, y = c.inp("u"), c.out
        return [f"if {u} >= {c.par('on')}:", f"    {y} = True",
                f"elif {u} <= {c.par('off')}:", f"    {y} = False",
                "else:", f"    {y} = {c.state('q')}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('q')} = {c.out}"]


class Latch(Block):
    name = "LATCH"
    family = "decision"
    summary = "set/reset flip-flop, reset wins: y = false if reset, true if set, else unchanged"
    details = (
        "y[k] = false if reset[k], else true if set[k], else y[k-1], with y[-1] = ic. When set "
        "and reset are both true, reset wins (a reset-dominant latch, IEC 61131-3's RS): a "
        "trip or an interlock must hold against a standing set. For a set-dominant latch, "
        "write LATCH(s, r and not s). Both inputs are feedthrough: the output at t_k reflects "
        "set and reset at t_k.")
    sampled = True
    output_type = BOOL
    args = (
        port("set", "makes the output true", type=BOOL),
        port("reset", "makes the output false (wins over set)", type=BOOL),
        param("ic", False, "output before the first set or reset (true or false)"),
    )

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("q", "disc", "latch state", "b1")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        _check_bool_ic(self, node, values)

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('q')} = {_bool_par(c, 'ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        y = c.out
        return [f"if {c.inp('reset')}:", f"    {y} = False",
                f"elif {c.inp('set')}:", f"    {y} = True",
                "else:", f"    {y} = {c.state('q')}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('q')} = {c.out}"]


class Edge(Block):
    name = "EDGE"
    family = "decision"
    summary = "edge detector: true for the one frame in which the condition u changed"
    details = (
        "Compares u[k] with u[k-1]: `rising` is true when u[k] and not u[k-1], `falling` when "
        "u[k-1] and not u[k], `either` when they differ. Before frame 0 the input is taken to "
        "be `ic` (false unless given, as an IEC 61131-3 R_TRIG starts): a condition that is "
        "true from t = 0 gives a rising edge on frame 0; give ic = true to ignore it. (An "
        "`on rise(...)` event never fires on frame 0.) Inside a task, the previous value is "
        "the one of the task's previous run.")
    sampled = True
    output_type = BOOL
    args = (
        port("u", "the condition", type=BOOL),
        choice("kind", ("rising", "falling", "either"), "rising", "which change is detected"),
        param("ic", False, "the value of u before frame 0 (true or false)"),
    )

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("p", "disc", "previous input", "b1")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        if values["ic"] not in (0.0, 1.0):
            raise self.fail(node, "ic", f"ic is the input before frame 0: true or false (or 1 "
                                        f"or 0), got {values['ic']:g}")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('p')} = {_bool_par(c, 'ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        u, p = f"({c.inp('u')})", c.state("p")
        change = {"rising": f"{u} and not {p}", "falling": f"{p} and not {u}",
                  "either": f"{u} != {p}"}[node.statics["kind"]]
        return [f"{c.out} = {change}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('p')} = {c.inp('u')}"]


class Count(Block):
    name = "COUNT"
    family = "decision"
    summary = "counter: counts rising edges of up (or frames with up true); reset sets it to 0"
    details = (
        "With mode = edges (the default), y[k] = y[k-1] + 1 in a frame where `up` rose "
        "(up[k] and not up[k-1], with up taken as false before frame 0, so an `up` true from "
        "t = 0 counts once on frame 0); with mode = frames, in every frame where `up` is true. "
        "`reset` is a level: while it is true the output is 0 and nothing is counted (reset "
        "wins over an edge in the same frame; an `up` that stays true through the reset is "
        "not counted again when the reset ends). y[-1] = 0. The count includes frame k's edge "
        "(both inputs are feedthrough). The output is real, exact up to 2^53 counts.")
    sampled = True
    args = (
        port("up", "the condition whose rising edges (or true frames) are counted", type=BOOL),
        port("reset", "while true, the count is 0", type=BOOL, default=False),
        choice("mode", ("edges", "frames"), "edges",
               "count rising edges of up, or frames in which up is true"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return dimensionless()

    def states(self, node: Node) -> list[StateSpec]:
        st = [StateSpec("n", "disc", "count")]
        if node.statics["mode"] == "edges":
            st.append(StateSpec("p", "disc", "previous input", "b1"))
        return st

    def finite_checks(self, node: Node, c: EmitContext) -> list[str]:
        return []  # a whole number of frames, always finite

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        lines = [f"{c.state('n')} = 0.0"]
        if node.statics["mode"] == "edges":
            lines.append(f"{c.state('p')} = False")
        return lines

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        up, n, y = f"({c.inp('up')})", c.state("n"), c.out
        counts = up if node.statics["mode"] == "frames" else f"{up} and not {c.state('p')}"
        return [f"if {c.inp('reset')}:", f"    {y} = 0.0",
                f"elif {counts}:", f"    {y} = {n} + 1.0",
                "else:", f"    {y} = {n}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        lines = [f"{c.state('n')} = {c.out}"]
        if node.statics["mode"] == "edges":
            lines.append(f"{c.state('p')} = {c.inp('up')}")
        return lines


class Timer(Block):
    name = "TIMER"
    family = "decision"
    summary = "on-delay: y = true once u has been true continuously for delay seconds"
    details = (
        "If u became true at frame j (u[j-1] false, or j = 0) and has stayed true since, "
        "y[k] = t_k - t_j >= delay; y[k] is false whenever u[k] is false (the timer restarts). "
        "The elapsed time is a difference of frame times t = k*h, so it does not drift as a "
        "sum of h would; it is compared with a tolerance of 1e-6 step, as STEP's time is. So "
        "the output turns true on the first frame at or after the time u turned true plus "
        "`delay`: a delay that is not a whole number of frames is rounded up to the next "
        "frame. delay = 0 passes u through. Inside a task, the frames are the task's runs and "
        "the step is the task's.")
    sampled = True
    output_type = BOOL
    args = (
        port("u", "the condition to time", type=BOOL),
        param("delay", doc="how long u must stay true", dim=TIME),
    )

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("w", "disc", "previous input", "b1"),
                StateSpec("ton", "disc", "start time")]

    def finite_checks(self, node: Node, c: EmitContext) -> list[str]:
        return []  # a boolean and a frame time

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        d = values["delay"]
        if not d >= 0:
            raise self.fail(node, "delay", f"delay must not be negative, got {d:g} s")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('w')} = False", f"{c.state('ton')} = 0.0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        w, ton = c.state("w"), c.state("ton")
        elapsed = f"({c.t} - {ton} if {w} else 0.0)"  # 0 on the frame u turns true
        return [f"{c.out} = ({c.inp('u')}) and "
                f"{elapsed} + {_EPS_STEPS} * {c.h} >= {c.par('delay')}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        u, w, ton = c.inp("u"), c.state("w"), c.state("ton")
        return [f"if ({u}) and not {w}:", f"    {ton} = {c.t}", f"{w} = {u}"]


class SampleHold(Block):
    name = "SH"
    family = "decision"
    summary = "sample and hold: y = u in frames where trigger is true, else the last sample"
    details = (
        "y[k] = u[k] if trigger[k], else y[k-1], with y[-1] = ic. The trigger is a level: "
        "while it is true the output tracks u frame by frame, and it holds the value of the "
        "last frame in which the trigger was true. To sample once per rising edge, write "
        "SH(u, EDGE(trig)). Both inputs are feedthrough. A held value that is not finite "
        "stops the run, as any non-finite state does.")
    sampled = True
    args = (
        port("u", "the value to sample"),
        port("trigger", "sample u while this is true", type=BOOL),
        param("ic", 0.0, "output before the first trigger"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('u', 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("z", "disc", "held value")]

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('z')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.inp('u')} if {c.inp('trigger')} else {c.state('z')}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('z')} = {c.out}"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [If, Select, And, Or, Xor, Not, Hyst, Latch, Edge, Count, Timer, SampleHold]
