"""Shared fixtures. Every test session compiles into its own cache directory, so a test never
depends on what an earlier run left behind (and the warm-start test can count cache hits). The
workers of one session (pytest-xdist) share it: a program one of them compiled, the others load
(the cache writes by write-then-rename, so a race costs time, never a wrong file)."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "models" / "examples"

_CACHE = os.environ.get("BLOCKC_TEST_SESSION_CACHE")
_OWNS_CACHE = _CACHE is None  # the session's first process: it removes the cache at the end
if _OWNS_CACHE:  # (the workers it starts inherit the variable)
    _CACHE = tempfile.mkdtemp(prefix="blockc-test-cache-")
    os.environ["BLOCKC_TEST_SESSION_CACHE"] = _CACHE
os.environ["BLOCKC_CACHE_DIR"] = _CACHE
# The suite starts `python -m blockc` a few hundred times. Where bytecode is not written
# (PYTHONDONTWRITEBYTECODE, as on these machines) each start compiles blockc's modules from
# source again: the processes the tests start write it, in blockc's __pycache__ folders
# beside numba's cache of the runtime (the installed libraries have theirs already).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)


def pytest_sessionfinish(session, exitstatus) -> None:
    if _OWNS_CACHE and not hasattr(session.config, "workerinput"):
        shutil.rmtree(_CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def cache_dir() -> Path:
    return Path(_CACHE)


@pytest.fixture(scope="session")
def spring_pi():
    import blockc

    return blockc.compile_file(EXAMPLES / "spring_pi.blk")


@pytest.fixture()
def parts(tmp_path) -> tuple[Path, Path]:
    """The small plant and controller of tests/passes/test_merge.py as files: plant.blk, ctl.blk."""
    from tests.passes.test_merge import CONTROLLER, PLANT

    (tmp_path / "plant.blk").write_text(PLANT)
    (tmp_path / "ctl.blk").write_text(CONTROLLER)
    return tmp_path / "plant.blk", tmp_path / "ctl.blk"


def seed_the_controller(tmp_path: Path) -> None:
    """The `parts` fixture's controller given a parameter a scenario's seeds go to:
    ctl.seed."""
    ctl = tmp_path / "ctl.blk"
    ctl.write_text(ctl.read_text().replace("diagram ctl\n", "diagram ctl\n    param seed = 0\n"))


def served_scenario(scn, serve_program) -> tuple:
    """A scenario's runs served, in a thread (`experiment.run(scn, serve=...)`): each of its
    programs served by `serve_program(program, live)` (a live run paced to real time), which
    returns the server. Returned once the first server is up (or the scenario ended): the
    thread, a dict that gets the experiment as "exp", and the servers."""
    import threading
    import time

    from blockc.backends.live import Live
    from blockc.scenario import run as experiment

    servers: list = []

    def served(program) -> Live:
        live = Live(pace=1.0)
        servers.append(serve_program(program, live))
        return live

    done: dict = {}
    runner = threading.Thread(target=lambda: done.update(
        exp=experiment.run(scn, progress=False, serve=served)))
    runner.start()
    while not servers and runner.is_alive():  # (the system compiles first)
        time.sleep(0.05)
    return runner, done, servers


def compiled(tmp_path_factory, name: str, text: str):
    """The program of a diagram `text`, written to a file `name` of its own directory (a
    located file, as a user's is): what a module's `program` fixture compiles."""
    import blockc

    path = tmp_path_factory.mktemp(Path(name).stem) / name
    path.write_text(text)
    return blockc.compile_file(path)


def assert_error_at(load, path: Path, where: str, message: str) -> None:
    """`load(path)` fails with one message that starts with `path:line:col: ` and says
    `message`: how each located mistake in a YAML file is checked."""
    import blockc

    with pytest.raises(blockc.BlockcError) as info:
        load(path)
    text = str(info.value)
    assert text.startswith(f"{path}:{where}: "), text
    assert message in text


# Test files whose fixtures compile the same program: one worker runs them all, so that the
# program is compiled once (pytest-xdist's loadgroup; every other file is a group of its own).
# (The engine alone is compiled as one part whose machine code is the system's plant part:
# codegen/segments.py, generate_whole.)
SHARED_PROGRAMS = {
    "tests/models/test_closed_loop.py": "the torque-ramp system",
    "tests/models/test_engine4.py": "the torque-ramp system",
    "tests/scenario/test_run.py": "the torque-ramp system",
}


# The longest groups go to the workers first, so that no worker is left with one of them at the
# end while the other has nothing to do: xdist hands the groups out in the order they are
# collected, and the many short files that follow even out the end. (Longest first by their
# time in a run of the suite here: 136 s for the torque-ramp system's group, 55 to 30 s for the
# others.)
LONGEST_FIRST = ["the torque-ramp system", "tests/fmi/test_exchange.py",
                 "tests/backends/hw/test_link.py", "tests/build/test_segments.py",
                 "tests/fmi/test_block.py", "tests/fmi/test_values.py",
                 "tests/elab/test_deep_input.py", "tests/build/test_parts.py",
                 "tests/scenario/test_study.py", "tests/build/test_program.py",
                 "tests/cli/test_cli.py", "tests/passes/test_replication.py",
                 "tests/console/test_server.py", "tests/fuzz/test_fuzz.py"]


def pytest_collection_modifyitems(config, items) -> None:
    groups = {}
    for item in items:
        path = Path(item.fspath).relative_to(ROOT).as_posix()
        groups[item] = SHARED_PROGRAMS.get(path, path)
        item.add_marker(pytest.mark.xdist_group(groups[item]))
    rank = {group: i for i, group in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(groups[item], len(rank)))  # (stable: else as found)
