"""AST -> flat IR: instantiate subsystems, resolve every name, lower block calls to nodes.

Each diagram or subsystem instance is elaborated in a `Scope` whose names map to hierarchical
names (`ctl.pi.i`). Errors are collected per statement, so one run reports every independent
mistake of a file.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from . import ast
from .blocks import EXPR, REGISTRY, Block
from .blocks.base import ArgSpec
from .blocks.io import check_channels
from .consteval import ParamEvaluator, fold
from .errors import BlockcError, CompileErrors, Note, Span
from .ir import (
    Bin,
    Const,
    DiagramIR,
    Fn,
    IExpr,
    LogItem,
    Node,
    Par,
    ParamDecl,
    Sig,
    Task,
    Un,
    params_in,
)
from .loader import FileScope, Loader
from .runtime import FUNCTIONS
from .tasks import elaborate_task, resolve_periods
from .units import TIME, Quantity, UnitError, check_dim, parse_unit, scale

__all__ = ["elaborate", "METHODS", "DEFAULT_FRAME", "DEFAULT_METHOD"]

METHODS = ("euler", "ab2", "rk2", "rk4")
DEFAULT_FRAME = 100e-6
DEFAULT_METHOD = "rk4"
RESERVED = {"pi"}
KEYWORDS = {"diagram", "subsystem", "end", "import", "frame", "method", "param", "input",
            "output", "log", "and", "or", "not", "true", "false"}


@dataclass
class Instance:
    prefix: str  # "ctl."
    unit: ast.Unit
    outputs: list[str]


@dataclass
class Scope:
    prefix: str
    unit: ast.Unit
    files: FileScope
    params: dict[str, str] = field(default_factory=dict)  # local -> full name
    signals: dict[str, str] = field(default_factory=dict)
    instances: dict[str, Instance] = field(default_factory=dict)
    declared: dict[str, Span] = field(default_factory=dict)
    frac: str | None = None  # inside an event task: the detector whose output `frac` names


def _suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


def _statements(body, task: ast.TaskStmt | None = None):
    """Every statement of a body with the task it is in, task bodies included."""
    for stmt in body:
        yield stmt, task
        if isinstance(stmt, ast.TaskStmt):
            yield from _statements(stmt.body, stmt)


def _ports_of(unit: ast.Unit, kind: str) -> list[tuple[str, Span]]:
    return [p for s in unit.body if isinstance(s, ast.PortStmt) and s.kind == kind for p in s.names]


def _params_of(unit: ast.Unit) -> list[ast.ParamDef]:
    return [d for s in unit.body if isinstance(s, ast.ParamStmt) for d in s.defs]


class Elaborator:
    def __init__(self, loader: Loader, overrides: Mapping[str, Quantity],
                 frame: float | None = None):
        self.loader = loader
        self.frame_override = frame
        self.overrides = dict(overrides)
        self.nodes: list[Node] = []
        self.signals: dict[str, int] = {}
        self.signal_spans: dict[str, Span] = {}
        self.params: dict[str, ParamDecl] = {}
        self.structural: set[str] = set()
        self.logs: list[tuple[str, Span]] = []
        self.errors: list[BlockcError] = []
        self.evaluator = ParamEvaluator(self.params, self.overrides)
        self._anon = 0
        self._owner: str | None = None  # the node whose arguments are being lowered
        self.instance_outputs: dict[str, list[str]] = {}  # "loop.ctl" -> ["u"]
        self._unit_name = ""  # the diagram or subsystem being elaborated (for listings)
        self._caller_unit = ""
        self.failed: set[str] = set()  # signals whose definition had an error
        self.tasks: list[Task] = []
        self._task: int | None = None  # the task whose statements are being elaborated

    # ---------------------------------------------------------------- entry
    def top(self, files: FileScope) -> DiagramIR:
        if not files.diagrams:
            raise BlockcError(f"{files.path} defines no diagram (only subsystems); "
                              "a file to run needs 'diagram NAME ... end'")
        if len(files.diagrams) > 1:
            d = files.diagrams[1]
            raise BlockcError("a file may define only one diagram", d.name_span,
                              [Note("the first one", files.diagrams[0].name_span)])
        unit = files.diagrams[0]
        frame, frame_span, method = DEFAULT_FRAME, None, DEFAULT_METHOD
        scope = self.instantiate(unit, "", {}, {}, (unit.name,), files)
        first: dict[type, ast.Stmt] = {}
        for stmt in unit.body:
            if isinstance(stmt, ast.FrameStmt | ast.MethodStmt):
                if type(stmt) in first:
                    word = "frame" if isinstance(stmt, ast.FrameStmt) else "method"
                    self.errors.append(BlockcError(f"'{word}' is given twice", stmt.span,
                                                   [Note("first given here",
                                                         first[type(stmt)].span)]))
                    continue
                first[type(stmt)] = stmt
            if isinstance(stmt, ast.FrameStmt):
                frame_span = stmt.span
                frame = self._frame(stmt, scope)
            elif isinstance(stmt, ast.MethodStmt):
                if stmt.name not in METHODS:
                    self.errors.append(BlockcError(
                        f"unknown integration method '{stmt.name}'; choose one of "
                        f"{', '.join(METHODS)}{_suggest(stmt.name, METHODS)}", stmt.name_span))
                method = stmt.name
        for name in self.overrides:
            if name not in self.params:
                self.errors.append(BlockcError(
                    f"unknown parameter '{name}'{_suggest(name, self.params)}; parameters: "
                    f"{', '.join(self.params) or '(none)'}"))
        if self.frame_override is not None:
            frame = self.frame_override
        resolve_periods(self, frame)
        self.errors += check_channels(self.nodes)
        self._check_param_values()
        logs = self._resolve_logs()
        if self.errors:
            raise CompileErrors(self.errors)
        values = {n: self.evaluator.param(n)[0] for n in self.params}
        return DiagramIR(unit.name, files.path, frame, frame_span, method, self.nodes,
                         self.signals, self.params, self.structural, logs, values,
                         self.instance_outputs, self.tasks)

    def _frame(self, stmt: ast.FrameStmt, scope: Scope) -> float:
        try:
            e = self.lower(stmt.value, scope)
            value, dim = self.evaluator.eval(e)
            self._mark_structural(e)
        except BlockcError as exc:
            self.errors.append(exc)
            return DEFAULT_FRAME
        msg = check_dim(dim, TIME, "frame")
        if msg:
            self.errors.append(BlockcError(msg, stmt.value.span))
        elif not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
            self.errors.append(BlockcError(f"frame must be a positive time, got {value}",
                                           stmt.value.span))
        return float(value)

    def _check_param_values(self) -> None:
        for name in self.params:
            try:
                self.evaluator.param(name)
            except BlockcError as exc:
                self.errors.append(exc)

    # ---------------------------------------------------------------- units
    def instantiate(self, unit: ast.Unit, prefix: str, param_args: dict[str, IExpr],
                    input_args: dict[str, tuple[IExpr, str]], stack: tuple[str, ...],
                    files: FileScope) -> Scope:
        scope = Scope(prefix, unit, files)
        outer_unit, self._unit_name = self._unit_name, unit.name
        self._caller_unit = outer_unit
        try:
            self._elaborate_scope(scope, unit, prefix, param_args, input_args, stack)
        finally:
            self._unit_name = outer_unit
        return scope

    def _elaborate_scope(self, scope: Scope, unit: ast.Unit, prefix: str,
                         param_args: dict[str, IExpr],
                         input_args: dict[str, tuple[IExpr, str]],
                         stack: tuple[str, ...]) -> None:
        self._declare(scope)
        for d in _params_of(unit):
            full = prefix + d.name
            if d.name in param_args:
                expr = param_args[d.name]
            else:
                try:
                    expr = self.lower(d.value, scope)
                except BlockcError as exc:
                    self.errors.append(exc)
                    expr = Const(d.span, 0.0)
            self.params[full] = ParamDecl(full, expr, d.span)
        for name, _span in _ports_of(unit, "input"):
            if name not in input_args:  # a diagram with inputs: reported by _declare
                continue
            expr, text = input_args[name]
            self._add_node(  # located at the call, in the instantiating unit's text
                prefix + name, EXPR, {"value": expr}, {}, {}, expr.span, {},
                           f"{prefix}{name} = {text}    (input of {unit.name})",
                           unit=self._caller_unit)
        for stmt in unit.body:
            try:
                self._statement(stmt, scope, stack)
            except BlockcError as exc:
                self.errors.append(exc)
                if isinstance(stmt, ast.Assign):  # reported once: not again where it is used
                    self.failed.add(prefix + stmt.target)
        for name, span in _ports_of(unit, "output"):
            inst = scope.instances.get(name)
            if inst is not None and name in scope.signals:  # output = an instance's only output
                self._add_node(prefix + name, EXPR, {"value": Sig(span, inst.prefix +
                                                                  inst.outputs[0])},
                               {}, {}, span, {}, f"{prefix}{name} = {name}.{inst.outputs[0]}")

    def _declare(self, scope: Scope) -> None:
        unit, prefix = scope.unit, scope.prefix

        def declare(name: str, span: Span) -> bool:
            if name in KEYWORDS:
                self.errors.append(BlockcError(f"'{name}' is a reserved word and cannot name a "
                                               "signal or parameter", span))
                return False
            if name in RESERVED:
                self.errors.append(BlockcError(f"'{name}' is a built-in constant and cannot be "
                                               "redefined", span))
                return False
            if name in scope.declared:
                self.errors.append(BlockcError(f"'{name}' is defined twice", span,
                                               [Note("first defined here", scope.declared[name])]))
                return False
            scope.declared[name] = span
            return True

        # Declarations in text order, so "defined twice" points at the later one; the
        # statements of a task belong to the enclosing scope.
        for stmt, task in _statements(unit.body):
            if task is not None and not isinstance(stmt, ast.Assign | ast.LogStmt |
                                                   ast.TaskStmt):
                self.errors.append(BlockcError(
                    "a task holds equations and log statements only; declare parameters, "
                    "inputs and outputs outside it", stmt.span,
                    [Note("in this task", task.span)]))
            elif isinstance(stmt, ast.ParamStmt):
                for d in stmt.defs:
                    if declare(d.name, d.span):
                        scope.params[d.name] = prefix + d.name
            elif isinstance(stmt, ast.PortStmt) and stmt.kind == "input":
                for name, span in stmt.names:
                    if unit.kind == "diagram":
                        self.errors.append(BlockcError("a diagram has no inputs (declare a "
                                                       "subsystem to take inputs)", span))
                    elif declare(name, span):
                        scope.signals[name] = prefix + name
            elif isinstance(stmt, ast.Assign) and declare(stmt.target, stmt.target_span):
                sub = self._subsystem_call(stmt.value, scope)
                if sub is not None:
                    outs = [n for n, _ in _ports_of(sub, "output")]
                    scope.instances[stmt.target] = Instance(f"{prefix}{stmt.target}.", sub, outs)
                else:
                    scope.signals[stmt.target] = prefix + stmt.target
            elif isinstance(stmt, ast.FrameStmt | ast.MethodStmt) and unit.kind != "diagram":
                word = "frame" if isinstance(stmt, ast.FrameStmt) else "method"
                self.errors.append(BlockcError(f"'{word}' belongs to the top diagram, not to a "
                                               "subsystem", stmt.span))
        for name, span in _ports_of(unit, "output"):
            if unit.kind == "diagram":
                self.errors.append(BlockcError("a diagram has no outputs (log its signals "
                                               "instead)", span))
            elif name in scope.instances and len(scope.instances[name].outputs) == 1:
                scope.signals[name] = prefix + name  # an alias node is added in instantiate()
            elif name not in scope.signals:
                self.errors.append(BlockcError(f"output '{name}' is not defined in subsystem "
                                               f"'{unit.name}'", span))

    def _subsystem_call(self, e: ast.Expr, scope: Scope) -> ast.Unit | None:
        if isinstance(e, ast.Call) and e.func not in REGISTRY and e.func not in FUNCTIONS:
            return scope.files.subsystems.get(e.func)
        return None

    def _statement(self, stmt: ast.Stmt, scope: Scope, stack: tuple[str, ...]) -> None:
        if isinstance(stmt, ast.LogStmt):
            for item in stmt.items:
                path = _dotted(item)
                if path is None:
                    self.errors.append(BlockcError("log takes signal names (such as x or "
                                                   "ctl.loop.i)", item.span))
                else:
                    self.logs.append((scope.prefix + path, item.span))
            return
        if isinstance(stmt, ast.TaskStmt):
            elaborate_task(self, stmt, scope, stack)
            return
        if not isinstance(stmt, ast.Assign) or stmt.target not in scope.declared:
            return
        if stmt.target in scope.instances:
            self._instance(stmt, scope, stack)
            return
        full = scope.signals.get(stmt.target)
        if full is None:
            return
        text = f"{full} = {ast.render(stmt.value)}"
        value = stmt.value
        if isinstance(value, ast.Call) and value.func in REGISTRY:
            self._block_node(full, REGISTRY[value.func], value, scope, text, anonymous=False)
        else:
            expr = self.lower(value, scope, owner=full)
            self._add_node(full, EXPR, {"value": expr}, {}, {}, stmt.span, {}, text)

    # ---------------------------------------------------------------- subsystems
    def _instance(self, stmt: ast.Assign, scope: Scope, stack: tuple[str, ...]) -> None:
        inst = scope.instances[stmt.target]
        call = stmt.value
        assert isinstance(call, ast.Call)
        sub = inst.unit
        if sub.name in stack:
            chain = " -> ".join((*stack[stack.index(sub.name):], sub.name))
            raise BlockcError(f"subsystem '{sub.name}' instantiates itself ({chain})",
                              call.func_span)
        inputs = [n for n, _ in _ports_of(sub, "input")]
        params = [d.name for d in _params_of(sub)]
        matched = _match_args(call, [(n, True) for n in inputs] + [(p, False) for p in params],
                              f"subsystem '{sub.name}'")
        input_args: dict[str, tuple[IExpr, str]] = {}
        param_args: dict[str, IExpr] = {}
        for name, arg in matched.items():
            e = self.lower(arg.value, scope)
            if name in params:
                _require_const(e, f"parameter '{name}' of subsystem '{sub.name}'")
                param_args[name] = e
            else:
                input_args[name] = (e, ast.render(arg.value))
        self.instance_outputs[inst.prefix[:-1]] = inst.outputs
        self.instantiate(sub, inst.prefix, param_args, input_args, (*stack, sub.name),
                         self.loader.scope_of(sub))

    # ---------------------------------------------------------------- blocks
    def _block_node(self, name: str, block: Block, call: ast.Call, scope: Scope, text: str,
                    anonymous: bool) -> None:
        matched = _match_args(call, [(a.name, a.required) for a in block.args], block.name)
        inputs: dict[str, IExpr] = {}
        params: dict[str, IExpr] = {}
        statics: dict[str, object] = {}
        spans: dict[str, Span] = {}
        outer, self._owner = self._owner, name
        try:
            for spec in block.args:
                arg = matched.get(spec.name)
                if arg is not None:
                    spans[spec.name] = arg.value.span
                self._lower_arg(block, spec, arg, scope, call, inputs, params, statics)
        finally:
            self._owner = outer
        node = self._add_node(name, block, inputs, params, statics, call.span, spans, text,
                              anonymous)
        if node.task is not None and any(s.kind == "cont" for s in block.states(node)):
            raise BlockcError(f"{block.name} integrates continuously, every frame, and cannot "
                              "be inside a task: use a discrete block (DINT, ...) there",
                              call.span)
        block.check(node)

    def _lower_arg(self, block: Block, spec: ArgSpec, arg: ast.Arg | None, scope: Scope,
                   call: ast.Call, inputs, params, statics) -> None:
        where = f"{block.name}: argument '{spec.name}'"
        if spec.kind == "port":
            inputs[spec.name] = (self.lower(arg.value, scope) if arg else
                                 Const(call.span, spec.default))
        elif spec.kind == "param":
            if arg is None:
                params[spec.name] = Const(call.span, float(spec.default))
                return
            e = self.lower(arg.value, scope)
            _require_const(e, where)
            value, dim = self.evaluator.eval(e)
            msg = check_dim(dim, spec.dim, where)
            if msg:
                raise BlockcError(msg, arg.value.span)
            params[spec.name] = e
        elif spec.kind == "static":
            statics[spec.name] = (spec.default if arg is None
                                  else self._static_number(spec, arg, scope, where))
        elif spec.kind == "choice":
            if arg is None:
                statics[spec.name] = spec.default
                return
            v = arg.value
            word = (v.id if isinstance(v, ast.Name)
                    else v.value if isinstance(v, ast.String) else None)
            if word not in spec.choices:
                raise BlockcError(f"{where} must be one of {', '.join(spec.choices)}", v.span)
            statics[spec.name] = word
        elif spec.kind == "array":
            if arg is None:
                statics[spec.name] = spec.default
                return
            if not isinstance(arg.value, ast.Array):
                raise BlockcError(f"{where} must be a list of numbers: [1, 2, 3]", arg.value.span)
            values = []
            for item in arg.value.items:
                e = self.lower(item, scope)
                _require_const(e, where)
                self._mark_structural(e)
                values.append(float(self.evaluator.value(e)))
            statics[spec.name] = values
            statics[f"{spec.name}_spans"] = [i.span for i in arg.value.items]
        elif spec.kind == "matrix":
            if arg is None:
                statics[spec.name] = spec.default
                return
            rows = arg.value.items if isinstance(arg.value, ast.Array) else None
            if not rows or not all(isinstance(r, ast.Array) for r in rows):
                raise BlockcError(f"{where} must be a list of rows: [[1, 2], [3, 4]]",
                                  arg.value.span)
            values = []
            for row in rows:
                if len(row.items) != len(rows[0].items):
                    raise BlockcError(f"{where}: every row needs {len(rows[0].items)} values, "
                                      f"this one has {len(row.items)}", row.span)
                out_row = []
                for item in row.items:
                    e = self.lower(item, scope)
                    _require_const(e, where)
                    self._mark_structural(e)
                    out_row.append(float(self.evaluator.value(e)))
                values.append(out_row)
            statics[spec.name] = values
            statics[f"{spec.name}_spans"] = [[i.span for i in r.items] for r in rows]
        elif spec.kind == "string":
            if arg is None:
                statics[spec.name] = spec.default
                return
            if not isinstance(arg.value, ast.String):
                raise BlockcError(f"{where} must be a string in double quotes", arg.value.span)
            statics[spec.name] = arg.value.value

    def _static_number(self, spec: ArgSpec, arg: ast.Arg, scope: Scope, where: str):
        e = self.lower(arg.value, scope)
        _require_const(e, where)
        self._mark_structural(e)
        value = float(self.evaluator.value(e))
        span = arg.value.span
        if spec.integer and not value.is_integer():
            raise BlockcError(f"{where} must be a whole number, got {value:g}", span)
        if spec.minimum is not None and value < spec.minimum:
            raise BlockcError(f"{where} must be at least {spec.minimum:g}, got {value:g}", span)
        if spec.maximum is not None and value > spec.maximum:
            raise BlockcError(f"{where} must be at most {spec.maximum:g}, got {value:g}", span)
        return int(value) if spec.integer else value

    def _mark_structural(self, e: IExpr) -> None:
        """Parameters reached from `e` shape the generated code: changing them recompiles."""
        todo = params_in(e)
        while todo:
            p = todo.pop()
            if p in self.structural:
                continue
            self.structural.add(p)
            todo.extend(params_in(self.params[p].expr))

    def _add_node(self, name, block, inputs, params, statics, span, spans, text,
                  anonymous: bool = False, unit: str | None = None) -> Node:
        node = Node(len(self.nodes), name, block, inputs, params, statics, span, spans, text,
                    anonymous=anonymous,
                    unit=self._unit_name if unit is None else unit, task=self._task)
        if self._task is not None and self.tasks[self._task].event:
            node.after.append(self.tasks[self._task].event)
        self.nodes.append(node)
        self.signals[name] = node.id
        self.signal_spans[name] = span
        return node

    # ---------------------------------------------------------------- expressions
    def lower(self, e: ast.Expr, scope: Scope, owner: str | None = None) -> IExpr:
        """AST expression -> IR expression in `scope`; nested block calls become nodes."""
        if isinstance(e, ast.Number):
            if e.unit is None:
                return Const(e.span, e.value)
            try:
                factor, dim = parse_unit(e.unit)
            except UnitError as exc:
                raise BlockcError(str(exc), _unit_span(e)) from None
            return Const(e.span, scale(e.value, factor), dim)
        if isinstance(e, ast.Bool):
            return Const(e.span, e.value)
        if isinstance(e, ast.Name):
            return self._name(e, scope)
        if isinstance(e, ast.Member):
            return self._member(e, scope)
        if isinstance(e, ast.BinOp):
            return fold(Bin(e.span, e.op, self.lower(e.left, scope, owner),
                            self.lower(e.right, scope, owner)))
        if isinstance(e, ast.UnaryOp):
            inner = self.lower(e.operand, scope, owner)
            return inner if e.op == "+" else fold(Un(e.span, e.op, inner))
        if isinstance(e, ast.Call):
            return self._call(e, scope, owner)
        if isinstance(e, ast.Array):
            raise BlockcError("a list is only allowed as a block argument (such as x = [...])",
                              e.span)
        if isinstance(e, ast.String):
            raise BlockcError("a string is only allowed as a block argument (such as file = ...)",
                              e.span)
        raise TypeError(e)

    def _name(self, e: ast.Name, scope: Scope) -> IExpr:
        if e.id in scope.signals:
            return Sig(e.span, scope.signals[e.id])
        if e.id in scope.params:
            return Par(e.span, scope.params[e.id])
        if e.id in scope.instances:
            inst = scope.instances[e.id]
            if len(inst.outputs) == 1:
                return Sig(e.span, inst.prefix + inst.outputs[0])
            if not inst.outputs:
                raise BlockcError(f"instance '{e.id}' of '{inst.unit.name}' has no outputs, so "
                                  "it has no value", e.span)
            raise BlockcError(f"instance '{e.id}' of '{inst.unit.name}' has outputs "
                              f"{', '.join(inst.outputs) or '(none)'}: name one, as "
                              f"{e.id}.{inst.outputs[0] if inst.outputs else 'y'}", e.span)
        if e.id == "pi":
            return Const(e.span, math.pi)
        if e.id == "frac" and scope.frac is not None:
            return Sig(e.span, scope.frac)
        if e.id in REGISTRY or e.id in FUNCTIONS:
            raise BlockcError(f"'{e.id}' is a block or function: call it, as {e.id}(...)", e.span)
        known = list(scope.signals) + list(scope.params) + list(scope.instances)
        raise BlockcError(f"unknown name '{e.id}'{_suggest(e.id, known)}", e.span)

    def _member(self, e: ast.Member, scope: Scope) -> IExpr:
        if not isinstance(e.base, ast.Name) or e.base.id not in scope.instances:
            path = _dotted(e)
            raise BlockcError(f"'{path or ast.render(e.base)}' is not an output of a subsystem "
                              "instance of this scope", e.span)
        inst = scope.instances[e.base.id]
        if e.attr not in inst.outputs:
            raise BlockcError(
                f"'{e.attr}' is not an output of instance '{e.base.id}' (subsystem "
                f"'{inst.unit.name}'); outputs: {', '.join(inst.outputs) or '(none)'}"
                f"{_suggest(e.attr, inst.outputs)}", e.span)
        return Sig(e.span, inst.prefix + e.attr)

    def _call(self, e: ast.Call, scope: Scope, owner: str | None) -> IExpr:
        if e.func in FUNCTIONS:
            _, arity = FUNCTIONS[e.func]
            if any(a.name for a in e.args):
                raise BlockcError(f"function {e.func}() takes positional arguments only", e.span)
            if len(e.args) != arity:
                raise BlockcError(f"function {e.func}() takes {arity} argument"
                                  f"{'s' if arity != 1 else ''}, got {len(e.args)}", e.span)
            return fold(Fn(e.span, e.func, tuple(self.lower(a.value, scope, owner)
                                                 for a in e.args)))
        if e.func in REGISTRY:
            self._anon += 1
            base = owner or self._owner or f"{scope.prefix}_"
            name = f"{base}.{e.func}{self._anon}"
            self._block_node(name, REGISTRY[e.func], e, scope, ast.render(e), anonymous=True)
            return Sig(e.span, name)
        if e.func in scope.files.subsystems:
            raise BlockcError(f"a subsystem instance needs a name: write 'name = {e.func}(...)' "
                              "on a line of its own", e.span)
        known = list(REGISTRY) + list(FUNCTIONS) + list(scope.files.subsystems)
        raise BlockcError(f"unknown block or function '{e.func}'{_suggest(e.func, known)}",
                          e.func_span)

    # ---------------------------------------------------------------- logs
    def _resolve_logs(self) -> list[LogItem]:
        out: list[LogItem] = []
        seen = set()
        for label, span in self.logs:
            name = label
            outs = self.instance_outputs.get(name)
            if outs is not None and len(outs) == 1:  # an instance stands for its only output
                name = f"{name}.{outs[0]}"
            if name in self.failed or any(name.startswith(f + ".") for f in self.failed):
                continue
            if name not in self.signals:
                self.errors.append(BlockcError(f"log: unknown signal '{name}'"
                                               f"{_suggest(name, self.signals)}", span))
            elif label not in seen:
                seen.add(label)
                out.append(LogItem(name, span, label))
        return out


def _unit_span(e: ast.Number) -> Span:
    s = e.span
    if s.end_line == s.line and e.unit:
        return Span(s.file, s.line, max(s.col, s.end_col - len(e.unit)), s.line, s.end_col)
    return s


def _dotted(e: ast.Expr) -> str | None:
    if isinstance(e, ast.Name):
        return e.id
    if isinstance(e, ast.Member):
        base = _dotted(e.base)
        return f"{base}.{e.attr}" if base else None
    return None


def _require_const(e: IExpr, where: str) -> None:
    from .ir import signals_in

    sigs = signals_in(e)
    if sigs:
        raise BlockcError(f"{where} must be a constant expression, but '{sigs[0]}' is a signal",
                          e.span)


def _match_args(call: ast.Call, specs: list[tuple[str, bool]], what: str) -> dict[str, ast.Arg]:
    names = [n for n, _ in specs]
    out: dict[str, ast.Arg] = {}
    seen_named = False
    positional = 0
    for arg in call.args:
        if arg.name is None:
            if seen_named:
                raise BlockcError("a positional argument cannot follow a named one", arg.span)
            if positional >= len(names):
                raise BlockcError(f"{what} takes at most {len(names)} argument"
                                  f"{'s' if len(names) != 1 else ''} ({', '.join(names)}), "
                                  f"got {len(call.args)}", arg.span)
            out[names[positional]] = arg
            positional += 1
            continue
        seen_named = True
        if arg.name not in names:
            raise BlockcError(f"{what} has no argument '{arg.name}'{_suggest(arg.name, names)}; "
                              f"arguments: {', '.join(names) or '(none)'}",
                              Span(arg.span.file, arg.span.line, arg.span.col, arg.span.line,
                                   arg.span.col + len(arg.name)))
        if arg.name in out:
            raise BlockcError(f"argument '{arg.name}' is given twice", arg.span)
        out[arg.name] = arg
    for name, required in specs:
        if required and name not in out:
            raise BlockcError(f"{what}: missing argument '{name}'", call.span)
    return out


def elaborate(files: FileScope, loader: Loader, overrides: Mapping[str, Quantity],
              frame: float | None = None) -> DiagramIR:
    """Elaborate the file's diagram; `frame` replaces the diagram's own frame."""
    return Elaborator(loader, overrides, frame).top(files)
