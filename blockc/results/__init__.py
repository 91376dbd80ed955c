"""What a run leaves: the logged signals (`Result`), their files (CSV, NPZ) and pictures of them.
"""

from .result import Result, RunInfo

__all__ = ["Result", "RunInfo"]
