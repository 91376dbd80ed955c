"""A for loop over a replicated subsystem's instances, vectorized: each statement of its body
done for every instance at once, one vector instruction per operation (runtime/lanes.py).

The loop over the instances runs the body for instance 0, then 1, ...; each iteration reads only
its own instance's elements (`s12[i]`, `x12_x[i]`, `P[30 + i]`) and values from outside the loop,
which the loop does not change (docs/semantics.md, "Replicated subsystems"). So the statements may
as well run in the other order: each statement for every instance, then the next. The vectorized
body does that, with each local of the body one vector of the instances' values:

    o68 = ((o67 * s57) + ((1.0 - o67) * s58))     ->  o68 = wadd_(wmul_(o67, s57), ...)
    s68[i] = o68                                   ->  wst_(s68, 0, o68)
    o145 = (P[110 + i] * sq_(o144)) if (o144 < 1.0) else 0.0
                                 ->  o145 = wsel_(wlt_(o144, 1.0), wmul_(wld_(P, 110, 4), ...), 0.0)

Every lane computes what its iteration computed, with the same operations on the same operands
(a select computes both sides of a condition: they are pure, so that changes no lane). What has
no vector form runs lane by lane where it stands: a call without a vector instruction (pow, exp,
a table; under the lanes of its condition only, as the scalar code would have called it), a
statement that reads through an index (`IN[TI[4 + i]]`), or an `if` whose condition differs
between instances (an event's task). A loop whose body does anything else (assigns a local in
such an `if`, reads another instance's element of a row it writes) is left as it is.
"""

from __future__ import annotations

import ast
import math
import re
import textwrap
from dataclasses import dataclass, field

from ..runtime import MODULES
from .layout import Symbol

__all__ = ["LANES_MARK", "LOOP_MARK", "LoopVectorizer"]

LOOP_MARK = "# the instances of a for loop"
LANES_MARK = "the instances of a for loop as the lanes of vectors (codegen/lanes.py)"

# blockc's helpers that have a vector instruction, and theirs
_NATIVE = {"div_": "wdiv_", "sq_": "wsq_", "sqrt_": "wsqrt_", "floor_": "wfloor_",
           "min_": "wmin_", "max_": "wmax_", "clamp_": "wclamp_", "abs": "wabs_"}
_BINARY = {ast.Add: "wadd_", ast.Sub: "wsub_", ast.Mult: "wmul_", ast.Div: "wdiv_"}
_COMPARE = {ast.Lt: "wlt_", ast.LtE: "wle_", ast.Gt: "wgt_", ast.GtE: "wge_", ast.Eq: "weq_",
            ast.NotEq: "wne_"}
_BOOLEAN = (ast.Compare, ast.BoolOp)
_TABLES = ("tab1c_", "tab2c_")  # (a table read with its cached interval: a float first)
# the frame function's own arrays (its arguments and views), by dtype; any other is unknown
_ARGUMENTS = {**dict.fromkeys(("P", "TD", "IN", "OUT", "SIG", "LOG", "CHK", "XS", "Xf8", "FMV"),
                              "f8"), "Xb1": "b1"}
_FLOAT_VALUED = set(MODULES["core"]) | {"tab1_", "tab2_", "abs", "min", "max", "float"}


class _Keep(Exception):
    """The loop stays as it is."""


class _LaneByLane(Exception):
    """This statement runs lane by lane."""


def _call(name: str, *args: ast.expr) -> ast.Call:
    return ast.Call(func=ast.Name(name, ast.Load()), args=list(args), keywords=[])


def _is_boolean(node: ast.expr) -> bool:
    return isinstance(node, _BOOLEAN) or (isinstance(node, ast.UnaryOp)
                                          and isinstance(node.op, ast.Not))


@dataclass
class _Body:
    """One loop's body being vectorized."""

    n: int
    rows: dict[str, str]  # row array (one element per instance) -> dtype
    dtypes: dict[str, str]  # every array -> dtype
    written: set[str]  # arrays the body writes
    assigned: set[str]  # locals the body assigns
    lanes: set[str] = field(default_factory=set)  # locals that are vectors
    prefix: str = "w_"  # of the vector temporaries: unique in the function
    out: list[ast.stmt] = field(default_factory=list)
    temps: int = 0

    # ---- expressions
    def row_of(self, node: ast.expr) -> tuple[str, int] | None:
        """`arr[i]` -> (arr, 0); `P[30 + i]` -> ("P", 30); else None."""
        if not (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)):
            return None
        name, index = node.value.id, node.slice
        if isinstance(index, ast.Name) and index.id == "i" and name in self.rows:
            return name, 0
        if (name == "P" and isinstance(index, ast.BinOp) and isinstance(index.op, ast.Add)
                and isinstance(index.left, ast.Constant) and isinstance(index.left.value, int)
                and isinstance(index.right, ast.Name) and index.right.id == "i"):
            return name, index.left.value
        return None

    def reads_lanes(self, node: ast.AST) -> bool:
        return any((isinstance(x, ast.Name) and (x.id == "i" or x.id in self.lanes))
                   for x in ast.walk(node))

    def expr(self, node: ast.expr, guard: ast.expr | None = None) -> tuple[ast.expr, bool]:
        """The vector form of `node` and whether it is lanes (False: a scalar, unchanged)."""
        if not self.reads_lanes(node):
            self.check_scalar(node)
            return node, False
        row = self.row_of(node)
        if row is not None and self.rows.get(row[0], "f8") in ("f8", "b1"):
            return _call("wld_", ast.Name(row[0], ast.Load()), ast.Constant(row[1]),
                         ast.Constant(self.n)), True
        if isinstance(node, ast.Name):  # a vector local (`i` alone has no vector form)
            if node.id == "i":
                raise _Keep
            return node, True
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            (a, _), (b, _) = self.expr(node.left, guard), self.expr(node.right, guard)
            return _call(_BINARY[type(node.op)], a, b), True
        if isinstance(node, ast.UnaryOp):
            a, _ = self.expr(node.operand, guard)
            if isinstance(node.op, ast.USub):
                return _call("wneg_", a), True
            if isinstance(node.op, ast.Not):
                return _call("wnot_", a), True
            if isinstance(node.op, ast.UAdd):
                return a, True
            return self.lane_value(node, guard), True
        if isinstance(node, ast.BoolOp):
            name = "wand_" if isinstance(node.op, ast.And) else "wor_"
            values = [self.expr(v, guard)[0] for v in node.values]
            acc = values[0]
            for v in values[1:]:
                acc = _call(name, acc, v)
            return acc, True
        if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _COMPARE:
            (a, _), (b, _) = self.expr(node.left, guard), self.expr(node.comparators[0], guard)
            return _call(_COMPARE[type(node.ops[0])], a, b), True
        if isinstance(node, ast.IfExp):
            test, lanes = self.expr(node.test, guard)
            if lanes:
                test = self.bind(test)
                yes, _ = self.expr(node.body, self.both(guard, test))
                no, _ = self.expr(node.orelse, self.both(guard, _call("wnot_", test)))
                return _call("wsel_", test, yes, no), True
            yes, y = self.expr(node.body, self.both(guard, node.test))
            no, o = self.expr(node.orelse, self.both(guard, ast.UnaryOp(ast.Not(), node.test)))
            splat = ast.Constant(self.n)
            return ast.IfExp(test, yes if y else _call("wsplat_", yes, splat),
                             no if o else _call("wsplat_", no, splat)), True
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords
                and all(not isinstance(a, ast.Starred) for a in node.args)):
            if node.func.id in _NATIVE and not any(map(self.integer, node.args)):
                args = [self.expr(a, guard)[0] for a in node.args]
                return _call(_NATIVE[node.func.id], *args), True
            return self.lane_call(node.func.id, node.args, guard), True
        return self.lane_value(node, guard), True

    def lane_value(self, node: ast.expr, guard: ast.expr | None) -> ast.Name:
        """`node` computed lane by lane (as the scalar loop computed it) into a vector."""
        if self.integer(node):
            raise _Keep  # (a vector of it would be a float)
        self.check_own(node)
        result = self.temp()
        self.lanes.add(result)
        zero = "False" if _is_boolean(node) or self.dtype(node) == "b1" else "0.0"
        self.out.append(ast.parse(f"{result} = wsplat_({zero}, {self.n})").body[0])
        self.out.append(self.set_lanes(result, ast.unparse(self.lane_form(node)), guard))
        return ast.Name(result, ast.Load())

    def set_lanes(self, result: str, value: str, guard: ast.expr | None) -> ast.For:
        """The loop that sets each lane of `result` to `value` (the lane's code, in `i`), in
        the lanes where `guard` holds (every lane: None)."""
        assign = f"{result} = wset_({result}, i, {value})"
        if guard is not None:
            assign = f"if wget_({ast.unparse(self.bind(guard))}, i):\n        {assign}"
        return ast.parse(f"for i in range({self.n}):\n    {assign}").body[0]

    def lane_form(self, node: ast.AST) -> ast.AST:
        """`node` as one lane computes it: each vector local read as its lane i."""
        lanes = self.lanes

        class Lane(ast.NodeTransformer):
            def visit_Name(self, name: ast.Name) -> ast.expr:
                if name.id in lanes and isinstance(name.ctx, ast.Load):
                    return _call("wget_", name, ast.Name("i", ast.Load()))
                return name

        return Lane().visit(ast.parse(ast.unparse(node)).body[0])

    def check_own(self, node: ast.AST) -> None:
        """Code run lane by lane may read a row this loop writes only at its own instance's
        element (an index with `i` in it): another's would be read before or after the other
        lane's iteration wrote it, as the loop order decides."""
        for x in ast.walk(node):
            if (isinstance(x, ast.Subscript) and isinstance(x.value, ast.Name)
                    and x.value.id in self.written
                    and not any(isinstance(y, ast.Name) and y.id == "i"
                                for y in ast.walk(x.slice))):
                raise _Keep

    def check_scalar(self, node: ast.expr) -> None:
        """A value the same for every instance may not read a row this loop writes (it would
        read another instance's element, which the loop order decides)."""
        for x in ast.walk(node):
            if (isinstance(x, ast.Subscript) and isinstance(x.value, ast.Name)
                    and x.value.id in self.written):
                raise _Keep
            if isinstance(x, ast.Name) and x.id in self.assigned and x.id not in self.lanes:
                raise _Keep  # (a scalar local of the body: kept simple, never vectorized)

    @staticmethod
    def both(guard: ast.expr | None, test: ast.expr) -> ast.expr:
        return test if guard is None else _call("wand_", guard, test)

    def temp(self) -> str:
        self.temps += 1
        return f"{self.prefix}{self.temps}"

    def bind(self, value: ast.expr) -> ast.Name:
        """`value` computed once, into a vector local of its own."""
        name = self.temp()
        self.out.append(ast.Assign([ast.Name(name, ast.Store())], value, lineno=0))
        self.lanes.add(name)
        return ast.Name(name, ast.Load())

    def lane_call(self, func: str, args: list[ast.expr], guard: ast.expr | None) -> ast.Name:
        """`func` called for each lane (each lane of `guard` that is true), into a vector: its
        arguments vectors computed before (an integer one is read by each lane itself). Only
        blockc's arithmetic (runtime/core.py), whose value is a float."""
        if func not in _FLOAT_VALUED:
            raise _Keep  # (a noise generator's seed, an FMU's status: not a float)
        if func == "wrap_" and len(args) == 3 and not self.reads_lanes(args[1]) \
                and not self.reads_lanes(args[2]):
            return self.wrap(args, guard)
        lane_args = []
        for a in args:
            if any(map(self.integer, ast.walk(a))) or not self.reads_lanes(a):
                lane_args.append(a)
                continue
            value, _ = self.expr(a, guard)
            lane_args.append(value if isinstance(value, ast.Name) else self.bind(value))
        return self.lane_value(_call(func, *lane_args), guard)

    def wrap(self, args: list[ast.expr], guard: ast.expr | None) -> ast.Name:
        """wrap_(x, lo, hi) of a vector x: x itself when every lane is in [lo, hi) already (as
        wrap_ returns it); with constant bounds, every lane within a period of the interval
        computed as vectors (`near_wrap`); else wrap_ lane by lane."""
        x, _ = self.expr(args[0], guard)
        x = x if isinstance(x, ast.Name) else self.bind(x)
        lo, hi = (ast.unparse(a) for a in args[1:])
        result = self.temp()
        self.lanes.add(result)
        inside = f"wand_(wle_({lo}, {x.id}), wlt_({x.id}, {hi}))"
        lane_by_lane = self.set_lanes(result, f"wrap_(wget_({x.id}, i), {lo}, {hi})", guard)
        slow = self.near_wrap(x.id, args[1], args[2], inside, result, lane_by_lane)
        self.out += [ast.parse(f"{result} = {x.id}").body[0],
                     ast.If(ast.parse(f"not wall_({inside})", mode="eval").body, slow, [])]
        return ast.Name(result, ast.Load())

    def near_wrap(self, x: str, lo_node: ast.expr, hi_node: ast.expr, inside: str,
                  result: str, lane_by_lane: ast.stmt) -> list[ast.stmt]:
        """wrap_'s slow path: as vectors when the bounds are constants and every lane's
        a = x - lo is in (-w, 2w), w = hi - lo; else `lane_by_lane`.

        wrap_ takes r = fmod(a, w), which is exact: a itself for |a| < w, a - w for a in
        [w, 2w), where a - w is exact too (Sterbenz: w/2 <= a <= 2w). So the select below is
        fmod's value bit for bit, and the rest is wrap_'s own arithmetic on it."""
        try:
            lo, hi = ast.literal_eval(lo_node), ast.literal_eval(hi_node)
        except ValueError:
            return [lane_by_lane]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi)):
            return [lane_by_lane]
        lo, hi = float(lo), float(hi)
        w = hi - lo
        if not (math.isfinite(lo) and w > 0.0 and math.isfinite(2.0 * w)):
            return [lane_by_lane]
        a, r, y = self.temp(), self.temp(), self.temp()
        self.lanes |= {a, r, y}
        test = ast.parse(f"wall_(wand_(wgt_({a}, {-w!r}), wlt_({a}, {2.0 * w!r})))",
                         mode="eval").body
        body = ast.parse(
            f"{r} = wsel_(wge_({a}, {w!r}), wsub_({a}, {w!r}), {a})\n"
            f"{r} = wsel_(wlt_({r}, 0.0), wadd_({r}, {w!r}), {r})\n"
            f"{y} = wadd_({lo!r}, {r})\n"
            f"{result} = wsel_({inside}, {x}, wsel_(wlt_({y}, {hi!r}), {y}, {lo!r}))").body
        return [ast.parse(f"{a} = wsub_({x}, {lo!r})").body[0],
                ast.If(test, body, [lane_by_lane])]

    def dtype(self, node: ast.AST) -> str | None:
        """The dtype of the array element `node` reads (None: not an element)."""
        if not isinstance(node, ast.Subscript):
            return None
        base = node.value
        while isinstance(base, ast.Subscript):
            base = base.value
        if not isinstance(base, ast.Name):
            return "?"
        return self.dtypes.get(base.id, _ARGUMENTS.get(base.id, "?"))

    def integer(self, node: ast.AST) -> bool:
        """`node` reads an integer array's element (an index, a count): no vector of it."""
        return self.dtype(node) not in (None, "f8", "b1")

    # ---- statements
    def statement(self, st: ast.stmt) -> None:
        if _profile_mark(st):  # (a profiled kernel's clock: the same for every lane)
            self.out.append(st)
            return
        mark = len(self.out)
        try:
            self.vector_statement(st)
        except _LaneByLane:
            del self.out[mark:]
            self.lane_by_lane(st)

    def vector_statement(self, st: ast.stmt) -> None:
        if isinstance(st, ast.Assign) and len(st.targets) == 1:
            target = st.targets[0]
            if isinstance(target, ast.Name):
                value, lanes = self.expr(st.value)
                if not lanes:  # (every local of the body is a vector: one type each)
                    if any(self.integer(x) or (isinstance(x, ast.Call) and isinstance(
                            x.func, ast.Name) and x.func.id not in _FLOAT_VALUED)
                           for x in ast.walk(st.value)):
                        raise _Keep  # (an integer, or a value of unknown type)
                    value = _call("wsplat_", value, ast.Constant(self.n))
                self.lanes.add(target.id)
                self.out.append(ast.Assign([target], value, lineno=0))
                return
            row = self.row_of(target)
            if row is not None and self.rows.get(row[0]) in ("f8", "b1"):
                value, lanes = self.expr(st.value)
                if not lanes:
                    value = _call("wsplat_", value, ast.Constant(self.n))
                self.out.append(ast.Expr(_call("wst_", ast.Name(row[0], ast.Load()),
                                               ast.Constant(row[1]), value)))
                return
            raise _LaneByLane
        if isinstance(st, ast.If) and not self.reads_lanes(st.test):
            self.check_scalar(st.test)
            outer = self.out
            branches = []
            for body in (st.body, st.orelse):
                self.out = []
                for s in body:
                    self.statement(s)
                branches.append(self.out)
            self.out = outer
            self.out.append(ast.If(st.test, branches[0] or [ast.Pass()], branches[1]))
            return
        raise _LaneByLane

    def lane_by_lane(self, st: ast.stmt) -> None:
        """`st` as the scalar loop ran it, in a loop of its own. It may assign a local only as
        a table's value (`o7, x7_i[i] = tab1c_(...)`: a float, set lane by lane)."""
        locals_ = [x for x in ast.walk(st) if isinstance(x, ast.Name)
                   and isinstance(x.ctx, ast.Store)]
        table = (isinstance(st, ast.Assign) and isinstance(st.targets[0], ast.Tuple)
                 and isinstance(st.value, ast.Call) and isinstance(st.value.func, ast.Name)
                 and st.value.func.id in _TABLES
                 and all(e in st.targets[0].elts for e in locals_))
        if locals_ and not table:
            raise _Keep
        self.check_own(st)
        row = self.row_of(st.test) if isinstance(st, ast.If) and not st.orelse else None
        if row is not None and self.rows.get(row[0]) == "b1" and not locals_:
            # an event's task: the instances it fires in, looked for only if any fires
            mask = f"wld_({row[0]}, {row[1]}, {self.n})"
            self.out.append(ast.If(ast.parse(f"wany_({mask})", mode="eval").body,
                                   [ast.For(ast.Name("i", ast.Store()),
                                            _call("range", ast.Constant(self.n)),
                                            [self.lane_form(st)], [], lineno=0)], []))
            return
        lane = self.lane_form(st)
        body = [lane]
        for name in locals_:  # each lane's value into the local's vector
            scalar = self.temp()
            for x in ast.walk(lane):
                if isinstance(x, ast.Name) and x.id == name.id and isinstance(x.ctx, ast.Store):
                    x.id = scalar
            self.out.append(ast.parse(f"{name.id} = wsplat_(0.0, {self.n})").body[0])
            body.append(ast.parse(f"{name.id} = wset_({name.id}, i, {scalar})").body[0])
            self.lanes.add(name.id)
        self.out.append(ast.For(ast.Name("i", ast.Store()), _call("range", ast.Constant(self.n)),
                                body, [], lineno=0))


_LOCAL = re.compile(r"[ol]\d+(_\w+)?\Z")  # a block's output or local: the iteration's own
_CLOCK = ("_t0", "_t1")  # a profiled kernel's clock (codegen/profile.py)


def _profile_mark(st: ast.stmt) -> bool:
    """A statement of a profiled kernel's mark: its clock read after a block's output (a
    vector's, which the clock waits for as for a scalar), and its counters (a vectorized
    block is marked once for its instances)."""
    if isinstance(st, ast.Assign) and len(st.targets) == 1:
        target = st.targets[0]
        return isinstance(target, ast.Name) and target.id in _CLOCK
    return (isinstance(st, ast.AugAssign) and isinstance(st.target, ast.Subscript)
            and isinstance(st.target.value, ast.Name) and st.target.value.id in ("PROF", "PROFN"))


def _vectorize(loop: ast.For, n: int, rows: dict[str, str], dtypes: dict[str, str],
               prefix: str) -> list[list[ast.stmt]]:
    """The vector form of each statement of `loop`'s body (raises _Keep)."""
    written: set[str] = set()
    assigned: set[str] = set()
    for x in ast.walk(loop):
        if isinstance(x, ast.Name) and isinstance(x.ctx, ast.Store) and x.id != "i" \
                and x.id not in _CLOCK:
            assigned.add(x.id)
        if isinstance(x, ast.Subscript) and isinstance(x.ctx, ast.Store):
            base = x.value
            while isinstance(base, ast.Subscript):
                base = base.value
            if isinstance(base, ast.Name):
                written.add(base.id)
    if not all(_LOCAL.match(name) for name in assigned):
        raise _Keep
    body = _Body(n, rows, dtypes, written, assigned, prefix=prefix)
    seen: set[str] = set()
    out = []
    for st in loop.body:
        # a local read before the body assigns it would carry a value from instance to instance
        for x in ast.walk(st):
            if isinstance(x, ast.Name) and isinstance(x.ctx, ast.Load) and x.id in assigned \
                    and x.id not in seen:
                raise _Keep
        for x in ast.walk(st):
            if isinstance(x, ast.Name) and isinstance(x.ctx, ast.Store):
                seen.add(x.id)
        body.out = []
        body.statement(st)
        out.append(body.out)

    class Rename(ast.NodeTransformer):
        """The body's locals renamed: a vector has another type than the scalar of the same name
        a loop left as it is may have."""

        def visit_Name(self, node: ast.Name) -> ast.Name:
            return ast.Name(node.id + "w", node.ctx) if node.id in assigned else node

    return [[Rename().visit(st) for st in sts] for sts in out]


class LoopVectorizer:
    """Vectorizes the marked loops of one generated function (their temporaries are numbered
    across it, so that each name has one type)."""

    def __init__(self, symbols: dict[str, Symbol]):
        self.symbols = symbols
        self.loops = 0

    def lines(self, lines: list[str]) -> list[str]:
        """`lines` with each marked loop over the instances vectorized, where it can be."""
        out: list[str] = []
        j = 0
        while j < len(lines):
            line = lines[j]
            if not line.rstrip().endswith(LOOP_MARK):
                out.append(line)
                j += 1
                continue
            indent = len(line) - len(line.lstrip())
            end = j + 1
            while end < len(lines) and (not lines[end].strip()
                                        or len(lines[end]) - len(lines[end].lstrip()) > indent):
                end += 1
            out += self.loop(lines[j:end], indent)
            j = end
        return out

    def loop(self, lines: list[str], indent: int) -> list[str]:
        source = textwrap.dedent("\n".join(lines))
        loop = ast.parse(source).body[0]
        if not (isinstance(loop, ast.For) and isinstance(loop.iter, ast.Call)
                and len(loop.iter.args) == 1 and isinstance(loop.iter.args[0], ast.Constant)):
            return lines
        n = loop.iter.args[0].value
        rows = {s.name: s.dtype for s in self.symbols.values() if s.shape == (n,)}
        self.loops += 1
        try:
            body = _vectorize(loop, n, rows, {s.name: s.dtype for s in self.symbols.values()},
                              f"w{self.loops}_")
        except _Keep:
            return lines
        pad = " " * indent
        text = source.splitlines()
        out = [f"{pad}# {LANES_MARK}"]
        done = 1  # (the source's lines before this statement that are written out: the for)
        for st, vector in zip(loop.body, body, strict=True):
            out += [pad + x.strip() for x in text[done:st.lineno - 1] if x.strip().startswith("#")]
            done = st.end_lineno
            for v in vector:
                out += [pad + x for x in ast.unparse(ast.fix_missing_locations(v)).splitlines()]
        return out
