"""The test suite's own FMUs, built from the C sources beside this file (nothing downloaded).

Each model is `NAME.c` (the FMI functions it implements; `fmi2_unsupported.c` or
`fmi3_unsupported.c`, by its version, the others, and `fmi2_exchange.c` or `fmi3_exchange.c`
the model-exchange functions of a model without events) and `NAME.xml` (its model
description). `build(name, folder)` compiles the C files with gcc against the FMI headers
that fmpy ships, and zips the shared library and the description as `folder/NAME.fmu`, laid
out as the standard says (`modelDescription.xml`, `binaries/<platform>/<modelIdentifier>.so`).
"""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ElementTree
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

# the folder of a binary for this machine, by FMI version (the standard's names)
PLATFORM = {"2.0": "linux64", "3.0": "x86_64-linux"}


def headers() -> Path:
    """The FMI 2 and 3 headers fmpy ships."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def build(name: str, folder: Path, *, binary: bool = True) -> Path:
    """`folder/NAME.fmu`, compiled from tests/fmus/NAME.c and NAME.xml; without `binary`, an FMU
    whose binaries folder has no library for this platform."""
    description = (HERE / f"{name}.xml").read_text()
    root = ElementTree.fromstring(description)
    version = root.get("fmiVersion", "")
    kinds = [k for k in (root.find("CoSimulation"), root.find("ModelExchange")) if k is not None]
    assert kinds, f"{name}.xml has no CoSimulation or ModelExchange element"
    kind = kinds[0]  # (both interfaces of a model name one library)
    identifier = kind.get("modelIdentifier")
    folder.mkdir(parents=True, exist_ok=True)
    library = folder / f"{name}.so"
    # (the functions of the standard a model does not implement, shared by the models of its
    # version; the model-exchange functions of a model without events likewise)
    sources = [str(HERE / f"{name}.c"), str(HERE / f"fmi{version[0]}_unsupported.c")]
    if root.find("ModelExchange") is not None:
        sources.append(str(HERE / f"fmi{version[0]}_exchange.c"))
    # (the interfaces a model implements, said to the file of the functions it does not)
    exchange = [f"-DWITH_{macro}" for macro, element in (("MODEL_EXCHANGE", "ModelExchange"),
                                                          ("CO_SIMULATION", "CoSimulation"))
                if root.find(element) is not None]
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Werror", f"-I{headers()}",
                    *exchange, "-o", str(library), *sources, "-lm"],
                   check=True, capture_output=True, text=True)
    fmu = folder / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", description)
        if binary:
            z.write(library, f"binaries/{PLATFORM[version]}/{identifier}.so")
    return fmu
