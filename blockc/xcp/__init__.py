"""Live measurement and calibration of a run through ASAM XCP (issue 17): the memory map a
master sees (memory.py) and the A2L file that describes it (a2l.py)."""

from .a2l import write_a2l
from .memory import MemoryMap, memory_map

__all__ = ["MemoryMap", "memory_map", "write_a2l"]
