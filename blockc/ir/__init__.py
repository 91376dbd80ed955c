"""The intermediate representation between elaboration and code generation.

`exprs` holds the expression nodes, `ops` the one table of what each operator and function
means (types, dimensions, value, code), `ieee` the language's arithmetic in plain Python,
`diagram` the flat diagram of block nodes and its schedule, `names` the hierarchical names of
signals (`ctl.pi.kp`, `cyl[2].p`, `cyl[*].p`).
"""

from .diagram import (
    CHECK_FINITE,
    METHODS,
    DiagramIR,
    LogItem,
    Node,
    ParamDecl,
    Replica,
    Schedule,
    Task,
    resolve_path,
)
from .exprs import (
    BOOL,
    REAL,
    Bin,
    Each,
    Fn,
    IExpr,
    Literal,
    Par,
    PerInstance,
    Reduce,
    Sig,
    Un,
    expr_key,
    params_in,
    render,
    signals_in,
    transform,
    walk,
)

__all__ = [
    "BOOL", "REAL", "IExpr", "Literal", "Sig", "Each", "Par", "Bin", "Un", "Fn", "Reduce",
    "PerInstance", "walk", "transform", "signals_in", "params_in", "expr_key", "render",
    "CHECK_FINITE", "METHODS", "ParamDecl", "Node", "Task", "Replica", "LogItem", "DiagramIR",
    "Schedule", "resolve_path",
]
