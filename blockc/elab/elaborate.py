"""AST -> flat IR: instantiate subsystems, resolve every name, lower block calls to nodes.

Each diagram or subsystem instance is elaborated in a `Scope` whose names map to hierarchical
names (`ctl.pi.i`). Errors are collected per statement, so one run reports every independent
mistake of a file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..blocks import EXPR, REGISTRY
from ..blocks.io import check_channels
from ..errors import BlockcError, CompileErrors, Note, Span
from ..ir import (
    Const,
    DiagramIR,
    IExpr,
    LogItem,
    Node,
    ParamDecl,
    Replica,
    Sig,
    Task,
    resolve_path,
)
from ..syntax import ast
from ..syntax.loader import BUILTIN_NAMES, FileScope, Loader
from ..units import TIME, Quantity, check_dim
from .blockcall import BlockArgs, match_args
from .consteval import ParamEvaluator
from .lowering import Lowering, require_const
from .replication import declare_loop, elaborate_loop, expand_families
from .scope import Instance, Scope, suggest
from .tasks import elaborate_task, resolve_periods

__all__ = ["elaborate", "METHODS", "DEFAULT_FRAME", "DEFAULT_METHOD"]

METHODS = ("euler", "ab2", "rk2", "rk4")
DEFAULT_FRAME = 100e-6
DEFAULT_METHOD = "rk4"
RESERVED = {"pi"}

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


class Elaborator(BlockArgs, Lowering):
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
        self.replicas: list[Replica] = []
        self._rep: tuple[int, int] | None = None  # (replica, instance) being elaborated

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
                        f"{', '.join(METHODS)}{suggest(stmt.name, METHODS)}", stmt.name_span))
                method = stmt.name
        for name in self.overrides:
            if name not in self.params:
                self.errors.append(BlockcError(
                    f"unknown parameter '{name}'{suggest(name, self.params)}; parameters: "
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
                         self.instance_outputs, self.tasks, self.replicas)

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
        expand_families(self, scope)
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
            elif isinstance(stmt, ast.ForStmt):
                declare_loop(self, scope, stmt, declare)
            elif isinstance(stmt, ast.Assign) and stmt.index is not None:
                self.errors.append(BlockcError(
                    f"'{stmt.target}[...] = ' defines a replicated name: write it inside a for "
                    "loop (for k in 0..3 ... end)", stmt.target_span))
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
        if isinstance(e, ast.Call) and e.func not in BUILTIN_NAMES:
            return scope.files.subsystems.get(e.func)
        return None

    def _statement(self, stmt: ast.Stmt, scope: Scope, stack: tuple[str, ...]) -> None:
        if isinstance(stmt, ast.LogStmt):
            for item in stmt.items:
                try:
                    paths = self.paths(item, scope)
                except BlockcError as exc:
                    self.errors.append(exc)
                    continue
                if paths is None:
                    self.errors.append(BlockcError("log takes signal names (such as x, "
                                                   "ctl.loop.i or cyl[*].p)", item.span))
                else:
                    self.logs += [(scope.prefix + path, item.span) for path in paths]
            return
        if isinstance(stmt, ast.TaskStmt):
            elaborate_task(self, stmt, scope, stack)
            return
        if isinstance(stmt, ast.ForStmt):
            elaborate_loop(self, stmt, scope, stack)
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
        matched = match_args(call, [(n, True) for n in inputs] + [(p, False) for p in params],
                              f"subsystem '{sub.name}'")
        input_args: dict[str, tuple[IExpr, str]] = {}
        param_args: dict[str, IExpr] = {}
        for name, arg in matched.items():
            e = self.lower(arg.value, scope)
            if name in params:
                require_const(e, f"parameter '{name}' of subsystem '{sub.name}'")
                param_args[name] = e
            else:
                input_args[name] = (e, ast.render(arg.value))
        self.instance_outputs[inst.prefix[:-1]] = inst.outputs
        self.instantiate(sub, inst.prefix, param_args, input_args, (*stack, sub.name),
                         self.loader.scope_of(sub))

    def _add_node(self, name, block, inputs, params, statics, span, spans, text,
                  anonymous: bool = False, unit: str | None = None) -> Node:
        node = Node(len(self.nodes), name, block, inputs, params, statics, span, spans, text,
                    anonymous=anonymous,
                    unit=self._unit_name if unit is None else unit, task=self._task,
                    rep=self._rep)
        if self._task is not None and self.tasks[self._task].event:
            node.after.append(self.tasks[self._task].event)
        self.nodes.append(node)
        self.signals[name] = node.id
        self.signal_spans[name] = span
        return node

    # ---------------------------------------------------------------- logs
    def _resolve_logs(self) -> list[LogItem]:
        out: list[LogItem] = []
        seen = set()
        for label, span in self.logs:
            name = resolve_path(label, self.instance_outputs, self.signals)
            if label in self.failed or any(label.startswith(f + ".") for f in self.failed):
                continue
            if name is None:
                self.errors.append(BlockcError(f"log: unknown signal '{label}'"
                                               f"{suggest(label, self.signals)}", span))
            elif label not in seen:
                seen.add(label)
                out.append(LogItem(name, span, label))
        return out


def elaborate(files: FileScope, loader: Loader, overrides: Mapping[str, Quantity],
              frame: float | None = None) -> DiagramIR:
    """Elaborate the file's diagram; `frame` replaces the diagram's own frame."""
    return Elaborator(loader, overrides, frame).top(files)
