"""Elaboration: syntax trees to the flat IR.

In: the loaded files (`syntax.loader.FileScope`) and parameter overrides. Out: a `ir.DiagramIR`
of leaf blocks wired by hierarchical signal names, with parameters, tasks and replicas. Every
name is resolved here, subsystems are instantiated, block calls become nodes, constants fold and
parameters are evaluated with their dimensions. Errors are collected per statement.

One `ElabContext` (context.py) is the state of an elaboration, passed to every function:
`elaborate` (the diagram) -> `instantiate` (a definition in a scope) -> `lowering` (expressions)
and `blockcall` (block calls), with `replication` (for loops) and `tasks` (every, on).

The package imports nothing itself: a warm start needs only `consteval` (a run's parameters).
"""
