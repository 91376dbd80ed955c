"""FMUs (FMI 2.0 and 3.0) in a diagram: their model descriptions read and checked
(`description`), and a co-simulation FMU's instance made, initialized and freed through fmpy
(`instance`), its addresses handed to the compiled kernel (runtime/fmi_calls.py)."""

from .description import CO_SIMULATION, MODEL_EXCHANGE, FmuModel, FmuVariable, read_fmu

__all__ = ["CO_SIMULATION", "FmuModel", "FmuVariable", "MODEL_EXCHANGE", "read_fmu"]
