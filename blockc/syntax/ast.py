"""The syntax tree of a .blk file: plain frozen dataclasses, each carrying its `Span`."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import Span

__all__ = [
    "Expr", "Number", "Name", "String", "Bool", "Array", "Member", "Call", "Arg", "BinOp",
    "UnaryOp", "Stated", "UnitsStmt", "UNIT_CHECKS", "Index", "ForStmt", "Stmt", "FrameStmt",
    "MethodStmt", "ParamDef", "ParamStmt",
    "PortStmt", "LogStmt", "Assign", "TaskStmt", "Definition", "Import", "SourceFile", "render",
]


@dataclass(frozen=True)
class Expr:
    span: Span


@dataclass(frozen=True)
class Number(Expr):
    value: float
    unit: str | None = None


@dataclass(frozen=True)
class Name(Expr):
    id: str


@dataclass(frozen=True)
class String(Expr):
    value: str


@dataclass(frozen=True)
class Bool(Expr):
    value: bool


@dataclass(frozen=True)
class Array(Expr):
    items: tuple[Expr, ...]


@dataclass(frozen=True)
class Member(Expr):
    base: Expr
    attr: str


@dataclass(frozen=True)
class Index(Expr):
    """`base[index]`, or `base[*]` (index None: every instance of a replicated name)."""

    base: Expr
    index: Expr | None


@dataclass(frozen=True)
class Arg:
    name: str | None  # None for a positional argument
    value: Expr
    span: Span


@dataclass(frozen=True)
class Call(Expr):
    func: str
    args: tuple[Arg, ...]
    func_span: Span


@dataclass(frozen=True)
class BinOp(Expr):
    op: str  # + - * / ^ == != < <= > >= and or
    left: Expr
    right: Expr


@dataclass(frozen=True)
class UnaryOp(Expr):
    op: str  # - + not
    operand: Expr


UNIT_CHECKS = ("check", "strict", "off")  # what `units ...` at the top of a file may say


@dataclass(frozen=True)
class UnitsStmt:
    """`units strict` (or `units check`) at the top level of a file."""

    mode: str
    span: Span


@dataclass(frozen=True)
class Stated(Expr):
    """`operand as unit`: the value of an empirical law, stated to be in `unit`."""

    operand: Expr
    unit: str
    unit_span: Span


@dataclass(frozen=True)
class Stmt:
    span: Span


@dataclass(frozen=True)
class FrameStmt(Stmt):
    value: Expr


@dataclass(frozen=True)
class MethodStmt(Stmt):
    name: str
    name_span: Span


@dataclass(frozen=True)
class ParamDef:
    name: str
    value: Expr
    span: Span
    unit: tuple[str, Span] | None = None  # `in bar`: the unit it is shown in, and its place


@dataclass(frozen=True)
class ParamStmt(Stmt):
    defs: tuple[ParamDef, ...]


@dataclass(frozen=True)
class PortStmt(Stmt):
    kind: str  # "input" | "output"
    names: tuple[tuple[str, Span], ...]


@dataclass(frozen=True)
class LogStmt(Stmt):
    items: tuple[Expr, ...]
    units: tuple[tuple[str, Span] | None, ...] = ()  # per item: `in bar` (the unit, its place)


@dataclass(frozen=True)
class TaskStmt(Stmt):
    """`every PERIOD [offset OFFSET] ... end` or `on EVENT ... end`."""

    kind: str  # "every" | "on"
    trigger: Expr  # the period, or the event call (rise(...), fall(...), cross(...))
    offset: Expr | None
    body: tuple[Stmt, ...]


@dataclass(frozen=True)
class ForStmt(Stmt):
    """`for VAR in LO..HI ... end`: the body's definitions replicated for VAR = LO..HI."""

    var: str
    var_span: Span
    lo: Expr
    hi: Expr
    body: tuple[Stmt, ...]


@dataclass(frozen=True)
class Assign(Stmt):
    target: str
    target_span: Span
    value: Expr
    index: Expr | None = None  # `name[k] = ...` in a for loop


@dataclass(frozen=True)
class Definition:
    """A `diagram` or a `subsystem` definition."""

    kind: str
    name: str
    name_span: Span
    body: tuple[Stmt, ...]
    span: Span
    file: str = ""


@dataclass(frozen=True)
class Import:
    path: str
    span: Span


@dataclass
class SourceFile:
    path: str
    imports: list[Import] = field(default_factory=list)
    definitions: list[Definition] = field(default_factory=list)
    units: str = "check"  # `units strict`: how the dimensions of this file's numbers count


_PREC = {"or": 1, "and": 2, "==": 4, "!=": 4, "<": 4, "<=": 4, ">": 4, ">=": 4,
         "+": 5, "-": 5, "*": 6, "/": 6, "^": 8}


def render(e: Expr) -> str:
    """Re-render an expression from its tree (validated names, numbers and operators only).

    Generated code shows statements this way in comments, so no raw text of a user's file ever
    reaches a generated module.
    """
    return _render(e, 0)


def _render(e: Expr, outer: int) -> str:
    match e:
        case Number(value=v, unit=u):
            whole = float(v).is_integer() and abs(v) < 1e16  # (1e300 as 1e+300, not 301 digits)
            text = str(int(v)) if whole else repr(float(v))
            return f"{text} {u}" if u else text
        case Name(id=i):
            return i
        case String():
            return '"<string>"'
        case Bool(value=b):
            return "true" if b else "false"
        case Array(items=items):
            return "[" + ", ".join(_render(i, 0) for i in items) + "]"
        case Member(base=b, attr=a):
            return f"{_render(b, 9)}.{a}"
        case Index(base=b, index=i):
            return f"{_render(b, 9)}[{'*' if i is None else _render(i, 0)}]"
        case Call(func=f, args=args):
            inner = ", ".join((f"{a.name} = " if a.name else "") + _render(a.value, 0)
                              for a in args)
            return f"{f}({inner})"
        case BinOp(op=op, left=l, right=r):
            p = _PREC[op]
            right_p = p if op == "^" else p + 1
            left_p = p + 1 if op == "^" else p
            text = f"{_render(l, left_p)} {op} {_render(r, right_p)}"
            return f"({text})" if p < outer else text
        case Stated(operand=x, unit=u):
            text = f"{_render(x, 1)} as {u}"
            return f"({text})" if outer > 0 else text
        case UnaryOp(op=op, operand=x):
            p = 3 if op == "not" else 7
            text = f"not {_render(x, p)}" if op == "not" else f"{op}{_render(x, p)}"
            return f"({text})" if p < outer else text
    raise TypeError(f"cannot render {e!r}")
