"""The compile driver: from a source to a loaded kernel, and the caches that make a second
start warm.

In: a diagram file, diagram text or a system of parts, with options. Out: the IR, its schedule
and the generated module (`front`), and the imported module with its numba kernel (`cache`).
"""
