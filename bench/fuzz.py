"""Robustness of blockc's readers on fuzzed input: diagrams (`blockc.check`), scenarios
(`blockc.scenario.load.load`) and channel maps (`blockc.backends.hw.channel_map.load`).

What is measured: N cases drawn from tests/fuzz/strategies.py (valid diagrams from the grammar,
mutations of the repository's .blk files, scenarios and channel maps), each read in a worker
process with a per-case timeout and an address-space cap, counted by outcome:

  accepted   the reader returned
  located    a BlockcError whose every error has a position inside an existing file
  unlocated  a BlockcError without a position (or one outside the file): the input was a file
  crash      any other exception (also a failing `render()`, or a worker dying on a signal)
  timeout    the case ran past --timeout; its worker is killed
  memory     MemoryError, or the worker was killed by the kernel (the cap, or the OOM killer)

Every case is reproducible alone: case i of seed s is drawn from random.Random(f"{s}:{i}").
For each distinct failure (outcome, exception type, innermost blockc frames) the first case is
reduced (lines, then characters of the fuzzed file, keeping the same failure) within
--minimize seconds and saved under --save with its traceback.

Run: python bench/fuzz.py [--cases 10000] [--seed 1] [--timeout 10] [--workers 2]
                          [--memory-mib 2048] [--save /tmp/blockc_fuzz] [--minimize 60]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import random
import resource
import shutil
import sys
import tempfile
import time
from collections import Counter
from multiprocessing.connection import Connection, wait
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.fuzz.strategies import GENERATORS, OUTCOMES, Case, Outcome, run_case  # noqa: E402

# how often each generator is drawn: mutations of real files find the most
WEIGHTS = {"grammar": 2.0, "blk_mutation": 5.0, "scenario": 1.5, "channel_map": 1.5}
RECYCLE = 300  # cases per worker before a fresh one (SourceText keeps every text it saw)


def make_case(seed: int, i: int) -> tuple[str, Case]:
    rng = random.Random(f"{seed}:{i}")  # a str seed is hashed the same in every process
    name = rng.choices(list(WEIGHTS), list(WEIGHTS.values()))[0]
    return name, GENERATORS[name](rng)


def _worker(conn: Connection, seed: int, memory: int, scratch: str) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    while True:
        task = conn.recv()
        if task is None:
            return
        case = task if isinstance(task, Case) else make_case(seed, task)[1]
        where = Path(tempfile.mkdtemp(dir=scratch))
        try:
            outcome = run_case(case, where)
        except MemoryError:  # raised outside the reader (writing the case, the traceback)
            outcome = Outcome("memory", "MemoryError")
        finally:
            shutil.rmtree(where, ignore_errors=True)
        conn.send(outcome)


class Pool:
    """Worker processes that each read one case at a time; a case past the timeout is stopped
    by killing its worker (a reader stuck in C code or a thread cannot be interrupted)."""

    def __init__(self, workers: int, seed: int, timeout: float, memory: int, scratch: str):
        self.n, self.seed, self.timeout, self.memory, self.scratch = (
            workers, seed, timeout, memory, scratch)
        self.ctx = mp.get_context("fork")  # the parent has blockc loaded: workers start warm
        self.slots: list[dict] = [self._spawn() for _ in range(workers)]

    def _spawn(self) -> dict:
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker, args=(child, self.seed, self.memory,
                                                      self.scratch), daemon=True)
        proc.start()
        child.close()
        return {"proc": proc, "conn": parent, "task": None, "key": None, "t0": 0.0, "done": 0}

    def _replace(self, k: int) -> None:
        self.slots[k]["proc"].kill()
        self.slots[k]["proc"].join()
        self.slots[k] = self._spawn()

    def map(self, items):
        """(key, task) pairs in; (key, Outcome, seconds) out, in completion order."""
        items = iter(items)
        busy = 0
        while True:
            for k, s in enumerate(self.slots):
                if s["task"] is None:
                    nxt = next(items, None)
                    if nxt is None:
                        continue
                    if s["done"] >= RECYCLE:
                        self._replace(k)
                        s = self.slots[k]
                    s["key"], s["task"], s["t0"] = nxt[0], nxt[1], time.monotonic()
                    s["conn"].send(nxt[1])
                    busy += 1
            if busy == 0:
                return
            now = time.monotonic()
            left = min(s["t0"] + self.timeout - now for s in self.slots if s["task"] is not None)
            ready = wait([s["conn"] for s in self.slots if s["task"] is not None],
                         max(0.0, left))
            now = time.monotonic()
            finished = []
            for k, s in enumerate(self.slots):
                if s["task"] is None:
                    continue
                key, outcome = s["key"], None
                if s["conn"] in ready:
                    try:
                        outcome = s["conn"].recv()
                        s["done"] += 1
                    except (EOFError, OSError):  # the worker died
                        s["proc"].join()
                        code = s["proc"].exitcode
                        outcome = (Outcome("memory", "killed", f"worker exit {code}")
                                   if code == -9 else
                                   Outcome("crash", "worker died", f"worker exit {code}"))
                        self._replace(k)
                elif now - s["t0"] >= self.timeout:
                    outcome = Outcome("timeout", "timeout", f"over {self.timeout:g} s")
                    self._replace(k)
                if outcome is not None:
                    finished.append((key, outcome, now - s["t0"]))
                    self.slots[k]["task"] = None
                    busy -= 1
            yield from finished

    def one(self, case: Case) -> Outcome:
        return next(iter(self.map([(0, case)])))[1]

    def close(self) -> None:
        for s in self.slots:
            s["proc"].kill()
            s["proc"].join()


def minimize(pool: Pool, case: Case, signature: tuple, budget: float) -> Case:
    """The fuzzed file with as many lines, then characters, removed as keep the failure."""
    end = time.monotonic() + budget
    for unit in ("lines", "chars"):
        data = case.main
        parts = data.splitlines(keepends=True) if unit == "lines" else [bytes([b]) for b in data]
        chunk = max(1, len(parts) // 2)
        while time.monotonic() < end:
            i, changed = 0, False
            while i < len(parts) and time.monotonic() < end:
                trial = case.with_main(b"".join(parts[:i] + parts[i + chunk:]))
                if pool.one(trial).signature == signature:
                    parts, case, changed = parts[:i] + parts[i + chunk:], trial, True
                else:
                    i += chunk
            if chunk == 1 and not changed:
                break
            chunk = max(1, chunk // 2) if not changed or chunk > 1 else 1
    return case


def save(directory: Path, n: int, index: int, outcome: Outcome, first: Case, small: Case,
         count: int) -> Path:
    where = directory / f"{n:02d}-{outcome.kind}-{outcome.error.replace(' ', '_')}"
    shutil.rmtree(where, ignore_errors=True)
    for sub, case in (("case", first), ("minimal", small)):
        for rel, data in case.files:
            (where / sub / rel).parent.mkdir(parents=True, exist_ok=True)
            (where / sub / rel).write_bytes(data)
    info = {"case_index": index, "count": count, "kind": first.kind, "origin": first.origin,
            "entry": first.entry, "support": list(first.support), "outcome": outcome.kind,
            "error": outcome.error, "message": outcome.message, "where": outcome.where}
    (where / "case.json").write_text(json.dumps(info, indent=2) + "\n")
    (where / "traceback.txt").write_text(outcome.trace)
    return where


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per case")
    ap.add_argument("--workers", type=int, default=2)
    # 2 GiB holds a worker (about 0.2 GiB) and the 1 GiB thread stack that blockc's deep-input
    # retry reserves (blockc/limits.py)
    ap.add_argument("--memory-mib", type=int, default=2048, help="address space per worker")
    ap.add_argument("--save", type=Path, default=Path("/tmp/blockc_fuzz"))
    ap.add_argument("--minimize", type=float, default=60.0,
                    help="seconds spent reducing each distinct failure (0: keep as drawn)")
    ap.add_argument("--only", type=int, metavar="I", help="run case I alone and print it")
    args = ap.parse_args(argv)

    import blockc  # loaded and warmed before the workers fork from this process

    blockc.check(ROOT / "models" / "examples" / "spring_pi.blk")
    scratch = tempfile.mkdtemp(prefix="blockc-fuzz-")
    pool = Pool(args.workers, args.seed, args.timeout, args.memory_mib * 2**20, scratch)
    try:
        if args.only is not None:
            name, case = make_case(args.seed, args.only)
            print(f"case {args.only}: {name}, {case.origin}, entry {case.entry}")
            print(case.main.decode("utf-8", errors="replace"))
            print(pool.one(case))
            return 0
        t0 = time.perf_counter()
        counts: Counter[str] = Counter()
        by_gen: dict[str, Counter[str]] = {g: Counter() for g in GENERATORS}
        failures: dict[tuple, list] = {}  # signature -> [first index, outcome, count]
        slowest = (0.0, -1)
        for i, outcome, seconds in pool.map((i, i) for i in range(args.cases)):
            counts[outcome.kind] += 1
            by_gen[make_case(args.seed, i)[0]][outcome.kind] += 1
            slowest = max(slowest, (seconds, i))
            if outcome.kind not in ("accepted", "located"):
                entry = failures.setdefault(outcome.signature, [i, outcome, 0])
                entry[2] += 1
                if i < entry[0]:
                    entry[0], entry[1] = i, outcome
            if (i + 1) % 500 == 0:
                print(f"  {sum(counts.values())} cases, {time.perf_counter() - t0:.0f} s",
                      file=sys.stderr)
        wall = time.perf_counter() - t0
        print(f"{args.cases} cases, seed {args.seed}, {args.workers} workers: {wall:.1f} s wall "
              f"({args.cases / wall:.0f} cases/s); slowest case {slowest[1]} {slowest[0]:.1f} s")
        print(f"{'outcome':<12}" + "".join(f"{g:>14}" for g in GENERATORS) + f"{'total':>9}")
        for kind in OUTCOMES:
            print(f"{kind:<12}" + "".join(f"{by_gen[g][kind]:>14}" for g in GENERATORS) +
                  f"{counts[kind]:>9}")
        for n, (sig, (index, outcome, count)) in enumerate(sorted(failures.items(),
                                                                  key=lambda f: f[1][0])):
            first = make_case(args.seed, index)[1]
            small = minimize(pool, first, sig, args.minimize) if args.minimize else first
            where = save(args.save, n, index, outcome, first, small, count)
            text = small.main.decode("utf-8", errors="backslashreplace")
            print(f"\n[{n}] {outcome.kind}: {outcome.error}: {outcome.message}\n"
                  f"    {count} cases, first {index} ({first.origin}); at {outcome.where}\n"
                  f"    saved {where}; reduced {small.files[0][0]} ({len(small.main)} bytes):")
            shown = text if len(text) < 800 else text[:800] + "..."
            print("    | " + "\n    | ".join(line if len(line) < 200 else line[:200] + "..."
                                           for line in shown.splitlines()))
    finally:
        pool.close()
        shutil.rmtree(scratch, ignore_errors=True)
    return 1 if any(k in counts for k in ("crash", "timeout", "memory", "unlocated")) else 0


if __name__ == "__main__":
    sys.exit(main())
