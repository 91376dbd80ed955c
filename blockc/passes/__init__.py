"""Passes over the IR: IR in, IR (or a schedule of it) out.

`schedule` sorts the flat diagram by per-port feedthrough and finds algebraic loops, `typecheck`
types expressions, `grouping` turns the instances of a for loop into loop templates, `merge`
joins a plant and a controller into one system.
"""
