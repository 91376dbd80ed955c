"""FMUs (FMI 2.0 and 3.0) in a diagram: their model descriptions read and checked (fmpy)."""

from .description import CO_SIMULATION, MODEL_EXCHANGE, FmuModel, FmuVariable, read_fmu

__all__ = ["CO_SIMULATION", "FmuModel", "FmuVariable", "MODEL_EXCHANGE", "read_fmu"]
