"""The public API around the pipeline: the backend a program is compiled for, the hardware
backend reached lazily from the package, and the errors a user gets for mixing them."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import blockc
from tests.conftest import EXAMPLES, ROOT


def test_a_sim_program_refuses_a_link_and_a_hardware_program_needs_one(spring_pi) -> None:
    class NotALink:
        from blockc.backends.hw.hooks import HOOKS as hooks

    with pytest.raises(blockc.BlockcError, match="an I/O link needs a hardware kernel: this "
                                                 "program is compiled for the sim backend"):
        spring_pi.run(0.01, link=NotALink())
    hardware = blockc.compile_file(EXAMPLES / "spring_pi.blk", hardware=True)
    # (one part, run by the hardware backend's loop over parts, which calls the link; as one
    # kernel the link's calls are in the kernel's own text)
    from blockc.backends.hw.parts_loop import run_parts_hw_

    assert hardware.system is not None and hardware.system.loop() is run_parts_hw_
    one_kernel = blockc.Program(EXAMPLES / "spring_pi.blk", hardware=True, parts=False)
    assert "frame_start_(LINK, IN, k)" in one_kernel.source
    with pytest.raises(blockc.BlockcError, match="compiled for the hardware backend: a "
                                                 "hardware kernel runs on an I/O link"):
        hardware.run(0.01)
    with pytest.raises(blockc.BlockcError, match="link= takes an open I/O link of the "
                                                 "hardware backend, got object"):
        hardware.run(0.01, link=object())


def test_the_package_loads_the_hardware_backend_only_when_asked() -> None:
    code = ("import sys, blockc\n"
            "assert 'blockc.backends.hw.exchange' not in sys.modules\n"
            "from blockc import udp, shm, Behaviour\n"
            "assert udp.connect and shm.open_link and Behaviour(watchdog=3).watchdog == 3\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "ok", out.stderr


def test_parse_quantity_is_public_and_says_what_is_wrong() -> None:
    assert blockc.parse_quantity("100 us").value == pytest.approx(1e-4)
    assert blockc.parse_quantity("2.5").dim is None
    with pytest.raises(blockc.BlockcError, match="unknown unit 'kgg'"):
        blockc.parse_quantity("3 kgg")
    with pytest.raises(blockc.BlockcError, match="is not a number"):
        blockc.parse_quantity("three")


def test_a_subsystem_named_like_a_built_in_is_a_located_error(tmp_path) -> None:
    path = tmp_path / "lib.blk"
    path.write_text("subsystem LIMIT\n  input u\n  output y\n  y = u\nend\n\n"
                    "diagram d\n  x = LIMIT(1, 0, 2)\n  log x\nend\n")
    with pytest.raises(blockc.BlockcError) as info:
        blockc.check(path)
    assert str(info.value).startswith(f"{path}:1:11: 'LIMIT' is a built-in block or function")


def test_a_programs_source_is_a_path_given_as_text_or_a_path(spring_pi) -> None:
    """`Program("models/x.blk")` reads the file, as compile_file does (it used to read the
    string's characters as a diagram's text and name); a source of another kind is one
    message."""
    program = blockc.Program(str(EXAMPLES / "spring_pi.blk"))
    assert program.content_hash == spring_pi.content_hash
    for wrong in (42, ("diagram d", 3), None):
        with pytest.raises(blockc.BlockcError, match="a program's source is a .blk file's "
                                                     "path, \\(text, name\\) or a SystemSource"):
            blockc.Program(wrong)


def test_importing_blockc_turns_numbas_error_highlighting_off_unless_the_user_chose() -> None:
    """numba highlights the error of every overload it tries and discards while it types a call
    (15-30% of a compile): `import blockc` turns that off before numba loads, and keeps a value
    the user set."""
    key = "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING"
    code = ("import os, blockc, numba.core.errors as e; "
            f"print(repr(os.environ['{key}']), type(e.termcolor()).__name__)")
    env = {k: v for k, v in os.environ.items() if k != key}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["'1'", "NOPColorScheme"]
    out = subprocess.run([sys.executable, "-c", code], env={**env, key: ""},
                         capture_output=True, text=True, check=True)
    assert out.stdout.split()[0] == "''"
