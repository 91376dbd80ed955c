"""Fuzzing blockc's readers (tests/fuzz/strategies.py): whatever a diagram, a scenario or a
channel map holds, reading it returns or raises a BlockcError with a position; never another
exception. The command line turns such an error into status 1 without a traceback.

Bounded for CI: about 150 examples per reader, derandomized (the same inputs every run), and a
per-example alarm so that a reader that hangs fails the test instead of the job. The long
campaign, with timeouts and a memory cap in worker processes, is bench/fuzz.py.
"""

from __future__ import annotations

import contextlib
import io
import random
import signal
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz.strategies import (
    GENERATORS,
    Case,
    Outcome,
    gen_blk_mutation,
    gen_grammar,
    run_case,
)

SECONDS = 10  # per example: far above any case (the engine's check takes 0.3 s)

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def cases(gen) -> st.SearchStrategy[Case]:
    """The plain generator driven by Hypothesis' random, whose draws it can shrink."""
    return st.randoms(use_true_random=False).map(gen)


def _alarm(signum, frame):
    raise TimeoutError(f"a case took more than {SECONDS} s")


def read(case: Case) -> Outcome:
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(SECONDS)
    try:
        with tempfile.TemporaryDirectory() as where:
            return run_case(case, Path(where))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _shown(case: Case, outcome: Outcome) -> str:
    text = case.main.decode("utf-8", errors="backslashreplace")
    if len(text) > 3000:
        text = text[:3000] + f"... ({len(text)} characters)"
    return (f"{outcome.kind}: {outcome.error}: {outcome.message}\nat {outcome.where}\n"
            f"{case.kind} {case.entry} ({case.origin}):\n{text}\n{outcome.trace}")


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_a_reader_returns_or_raises_a_located_error(name: str) -> None:
    @FUZZ
    @given(cases(GENERATORS[name]))
    def check(case: Case) -> None:
        outcome = read(case)
        assert outcome.kind in ("accepted", "located"), _shown(case, outcome)

    check()


@settings(FUZZ, max_examples=60)
@given(cases(gen_grammar))
def test_a_diagram_built_from_the_grammar_is_accepted(case: Case) -> None:
    outcome = read(case)
    assert outcome.kind == "accepted", _shown(case, outcome)


def _cli_case(rng: random.Random) -> Case:
    case = gen_blk_mutation(rng)
    return case if rng.random() < 0.8 else case.with_main(b"diagram d\n  y = xx\nend\n")


@settings(FUZZ, max_examples=12)
@given(cases(_cli_case))
def test_check_on_the_command_line_fails_with_status_1_and_no_traceback(case: Case) -> None:
    from blockc.cli.main import main

    with tempfile.TemporaryDirectory() as where:
        path = case.write(Path(where))
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            status = main(["check", str(path)])
    text = err.getvalue()
    shown = f"status {status}\n{text}\n{case.main.decode('utf-8', errors='replace')[:2000]}"
    assert status in (0, 1), shown
    assert "Traceback" not in text and "internal error" not in text, shown
    if status == 1:
        assert ": error: " in text, shown
    else:
        assert text == "" and ": ok: " in out.getvalue(), shown
