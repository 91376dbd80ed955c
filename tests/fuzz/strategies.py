"""Fuzz cases for blockc's readers, and the oracle that classifies what a reader did with one.

Every generator is a plain function of a `random.Random` returning a `Case`, so that the
Hypothesis test (tests/fuzz/test_fuzz.py, through `st.randoms`) and the long-running script
(bench/fuzz.py, through `random.Random(seed)`) draw the same inputs:

  grammar      a small valid diagram built from the grammar (docs/language.md)
  blk_mutation a real .blk file (or a generated one) with bytes and tokens deleted, duplicated,
               inserted, lines swapped, truncated
  scenario     scenarios/*.yaml with values and keys changed, then sometimes text mutations
  channel_map  a channel map (docs/io.md) generated or from the docs, mutated the same way

A case is written into a directory beside copies of the files it refers to (imports, tables,
a scenario's plant and controller), so relative paths resolve as in the repository.
"""

from __future__ import annotations

import random
import re
import shutil
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]

OUTCOMES = ("accepted", "located", "unlocated", "crash", "timeout", "memory")


@dataclass(frozen=True)
class Case:
    kind: str  # "diagram", "scenario" or "channel_map": which reader takes it
    origin: str  # the generator, or the seed file and the mutations applied
    entry: str  # the file given to the reader, relative to the case's directory
    files: tuple[tuple[str, bytes], ...]  # written (relative path, content); the first is fuzzed
    support: tuple[str, ...] = ()  # repository directories copied first, same layout

    def write(self, where: Path) -> Path:
        for d in self.support:
            shutil.copytree(ROOT / d, where / d, dirs_exist_ok=True)
        for rel, data in self.files:
            (where / rel).parent.mkdir(parents=True, exist_ok=True)
            (where / rel).write_bytes(data)
        return where / self.entry

    @property
    def main(self) -> bytes:
        return self.files[0][1]

    def with_main(self, data: bytes) -> Case:
        return replace(self, files=((self.files[0][0], data), *self.files[1:]))


@dataclass(frozen=True)
class Outcome:
    kind: str  # one of OUTCOMES
    error: str = ""  # the exception's type
    message: str = ""  # its first line
    where: str = ""  # the innermost frames in blockc/ (file:line), to tell bugs apart
    trace: str = ""

    @property
    def signature(self) -> tuple[str, str, str]:
        """What tells one bug from another: the innermost blockc frame, not its callers."""
        return (self.kind, self.error, self.where.split(" < ")[0])


# ---- the oracle


def _read(kind: str):
    if kind == "diagram":
        import blockc
        return blockc.check
    if kind == "scenario":
        from blockc.scenario.load import load
        return load
    from blockc.backends.hw.channel_map import load
    return load


def _blockc_frames(tb) -> str:
    frames = [f for f in traceback.extract_tb(tb) if "/blockc/" in f.filename]
    return " < ".join(f"{f.filename.split('/blockc/')[-1]}:{f.lineno}" for f in frames[::-1][:3])


def _unlocated(exc, where: Path) -> str:
    """'' if every error of `exc` has a span inside a file that exists, within its lines."""
    for one in getattr(exc, "errors", [exc]):
        span = one.span
        if span is None:
            return f"no position: {one.message.splitlines()[0][:200]}"
        p = Path(span.file)
        if not p.is_file():
            return f"span in a file that does not exist: {span}"
        lines = p.read_bytes().count(b"\n") + 1
        if not (1 <= span.line <= lines and span.col >= 1):
            return f"span {span.line}:{span.col} outside the file's {lines} lines"
    return ""


def run_case(case: Case, where: Path) -> Outcome:
    """Read the case with its reader in this process; `where` is an empty directory."""
    from blockc.errors import BlockcError

    path = case.write(where)
    try:
        _read(case.kind)(path)
    except BlockcError as exc:
        try:
            exc.render()  # the command line renders every error: that must not fail either
        except Exception as bad:
            return Outcome("crash", type(bad).__name__, f"render(): {bad}"[:300],
                           _blockc_frames(bad.__traceback__), traceback.format_exc())
        problem = _unlocated(exc, where)
        if problem:
            return Outcome("unlocated", type(exc).__name__, problem,
                           _blockc_frames(exc.__traceback__), traceback.format_exc())
        return Outcome("located", type(exc).__name__, str(exc).split("\n")[0][:300])
    except MemoryError as exc:
        return Outcome("memory", "MemoryError", "", _blockc_frames(exc.__traceback__))
    except Exception as exc:
        first = (str(exc).splitlines() or [""])[0][:300]
        return Outcome("crash", type(exc).__name__, first, _blockc_frames(exc.__traceback__),
                       traceback.format_exc())
    return Outcome("accepted")


# ---- byte and token mutations

KEYWORDS = ["diagram", "subsystem", "end", "import", "frame", "method", "param", "input",
            "output", "log", "and", "or", "not", "true", "false", "every", "offset", "on", "for",
            "in", "frames", "frac", "pi", "rise", "fall", "cross"]
BLOCKS = ["INT", "DINT", "LIMIT", "TAB1", "TAB2", "STEP", "CONST", "DELAY", "IF", "LAG", "SINE",
          "TIME", "HYST", "SELECT", "EDGE", "COUNT", "DPI", "ADC", "DAC", "DIN", "DOUT", "NOISE",
          "PROFILE", "MAVG"]
PUNCT = ["+", "-", "*", "/", "^", "==", "!=", "<", "<=", ">", ">=", "=", ",", ".", "..", "[",
         "]", "(", ")", "[*]", "\\\n", "#", '"', "'", ":", ";", "{", "}", "@", "$"]
NUMBERS = ["1e400", "9" * 5000, "nan", "inf", "0", "-0", "1e-400", "0x10", "1_000", "2.", ".5",
           "0..3", "0..5000", "4096", "1e308", "2^53", "9007199254740993", "1e16", "-1"]
UNITS = ["km^400", "m/s^2", "rpm", "deg", "kg*m^2", "s^-99999999999", "us", "Hz", "frames",
         "m^9999999999999999999", "degC", "rev", "ms", "kg/m/s/A/K/rad", "Nm"]
SPECIAL = ["\x00", "é", "\u202e", "\U0001d4e7", "\ufeff", "\r", "\t", "\n", "\x0c", "\udcff",
           "\"/dev/zero\"", "\"/dev/urandom\"", "\"..\"", "\"\"", "\"valve_flow.csv\"",
           "\"" + "a/" * 300 + "\"", "(" * 600, "abs(" * 450, "+1" * 10_001, "[" * 600,
           "x" * 5000, "\n  end\nend\n", "\ndiagram d\nend\n", "\nimport \"pi_lib.blk\"\n"]
YAML_VOCAB = [": ", "- ", "{", "}", "[", "]", "&a ", "*a", "!!python/object:os.system ",
              "<<: *a", "? ", "|", ">", "%YAML 1.1\n", "---\n", "...\n", "!!binary ", "~",
              "!!int ", "!!float ", ".nan", ".inf", "0o17", "2001-12-14", "null", "yes",
              "&a [*a]", "[" * 3000]
VOCAB = KEYWORDS + BLOCKS + PUNCT + NUMBERS + UNITS + SPECIAL + [" ", "  ", "x", "y", "k[*]"]
TOKEN = re.compile(r"\s+|[A-Za-z_][A-Za-z0-9_]*|\d+\.?\d*(?:[eE][-+]?\d+)?|\.\.|[=!<>]=|.",
                   re.S)


def _span(rng: random.Random, n: int) -> tuple[int, int]:
    length = min(n, rng.choice([1, 1, 2, 3, 5, 8, 16, 40, 200]))
    start = rng.randrange(n - length + 1)
    return start, start + length


def mutate(rng: random.Random, text: str, vocab: list[str], count: int) -> tuple[bytes, str]:
    """`count` mutations of `text`, on characters or on tokens; the bytes and what was done."""
    done = []
    for _ in range(count):
        op = rng.choice(["delete", "duplicate", "insert", "insert", "swap", "truncate",
                         "retoken", "bytes"])
        if op in ("delete", "duplicate", "insert", "retoken") and rng.random() < 0.5:
            units = TOKEN.findall(text)  # the same operation on whole tokens
        else:
            units = list(text)
        if not units:
            units = [""]
        a, b = _span(rng, len(units))
        if op == "delete":
            units[a:b] = []
        elif op == "duplicate":
            units[a:a] = units[a:b]
        elif op == "insert":
            units[a:a] = [rng.choice([" ", ""]) + rng.choice(vocab) + rng.choice([" ", ""])]
        elif op == "retoken":
            units[a] = rng.choice(vocab)
        elif op == "swap":
            lines = text.split("\n")
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            units = ["\n".join(lines)]
        elif op == "truncate":
            units = units[:rng.randrange(len(units) + 1)]
        text = "".join(units)
        done.append(op)
    data = text.encode("utf-8", errors="surrogatepass")
    if "bytes" in done:  # an encoding YAML or the parser may not take
        i = rng.randrange(len(data) + 1)
        data = data[:i] + rng.choice([b"\xff", b"\xc3", b"\xef\xbb\xbf", b"\xed\xa0\x80",
                                      b"\x00\x00", b"\xfe\xff"]) + data[i:]
    return data, "+".join(done)


# ---- valid diagrams from the grammar


class _Scope:
    """The names a diagram or subsystem has made so far: statements only read earlier names,
    except a state's input, which may read its own output (feedback through a state)."""

    def __init__(self, rng: random.Random, in_sub: bool):
        self.rng, self.in_sub = rng, in_sub
        self.reals: list[str] = []
        self.bools: list[str] = []
        self.params: list[str] = []  # without a dimension: usable in any expression
        self.n = 0
        self.lines: list[list[str]] = []  # statements, each one or more lines (a task, a loop)

    def new(self, prefix: str) -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def number(self) -> str:
        return self.rng.choice(["0", "1", "2.5", "1e-3", ".5", "2.", "3E2", "0.25", "10"])

    def real(self, depth: int = 0, extra: tuple[str, ...] = ()) -> str:
        r = self.rng
        pool = self.reals + self.params + list(extra)
        pick = r.randrange(9 if depth < 3 else 2)
        if pick == 0 or not pool:
            return self.number()
        if pick == 1:
            return r.choice(pool)
        if pick in (2, 3):
            op = r.choice(["+", "-", "*", "/", "^"])
            right = r.choice(["2", "-1", "0.5", "3"]) if op == "^" else self.real(depth + 1, extra)
            return f"({self.real(depth + 1, extra)}) {op} ({right})"
        if pick == 4:
            return f"-({self.real(depth + 1, extra)})"
        if pick == 5:
            fn = r.choice(["sin", "cos", "abs", "sqrt", "exp", "atan", "floor", "sign", "tanh"])
            return f"{fn}({self.real(depth + 1, extra)})"
        if pick == 6:
            fn = r.choice(["min", "max", "atan2", "hypot", "mod", "pow"])
            return f"{fn}({self.real(depth + 1, extra)}, {self.real(depth + 1, extra)})"
        if pick == 7 and (self.bools or depth < 2):
            return f"({self.cond(depth + 1, extra)})"  # a bool counts as 1.0 or 0.0
        return f"wrap({self.real(depth + 1, extra)}, 0, 1)"

    def cond(self, depth: int = 0, extra: tuple[str, ...] = ()) -> str:
        r = self.rng
        pick = r.randrange(5 if depth < 3 else 1)
        if pick == 0 or (pick == 1 and not self.bools):
            op = r.choice(["<", ">", "<=", ">=", "!=", "=="])
            return f"{self.real(depth + 1, extra)} {op} {self.real(depth + 1, extra)}"
        if pick == 1:
            return r.choice(self.bools)
        if pick == 2:
            return f"not ({self.cond(depth + 1, extra)})"
        if pick == 3:
            return r.choice(["true", "false"])
        return f"({self.cond(depth + 1, extra)}) {r.choice(['and', 'or'])} " \
               f"({self.cond(depth + 1, extra)})"

    def block(self, name: str, in_task: bool) -> tuple[str, bool]:
        """A block call defining `name`, and whether its output is a bool."""
        r, u = self.rng, self.real
        calls = [
            (f"DINT({u(1, (name,))}, lower = -{r.randint(1, 9)}, upper = {r.randint(1, 9)})",
             False),
            (f"LIMIT({u()}, -1, {r.choice(['1', '2.5', 'pi'])})", False),
            (f"TAB1({u()}, x = [0, 0.5, 2], y = [{self.number()}, 1, -1]"
             f"{r.choice(['', ', extrap = linear', ', extrap = clamp'])})", False),
            (f"STEP(at = {r.choice(['1 ms', '0.2 s', '0', '5 us'])}, to = {self.number()})",
             False),
            (f"CONST({r.choice(self.params + ['4.5', '1e-9'])})", False),
            (f"DELAY({u(1, (name,))}, n = {r.randint(1, 5)}, ic = {self.number()})", False),
            (f"IF({self.cond()}, {u()}, {u()})", False),
            (f"IF({self.cond()}, true, {self.cond()})", True),
            ("TIME()", False),
            (f"HYST({u()}, on = 1, off = {r.choice(['0', '-1', '0.5'])})", True),
            (f"RAMP(slope = {self.number()}, start = 1 ms)", False),
        ]
        if not in_task:  # tasks hold no continuous blocks
            calls += [
                # (a bare wrap: the integrand may be the integrator itself, x' = x, which is
                # dimensionally sound only if nothing says what x is)
                (f"INT({u(1, (name,))}, ic = {self.number()}"
                 f"{r.choice(['', ', lower = -5', ', wrap = 720', ', upper = 3'])})", False),
                (f"LAG({u()}, {r.choice(['10 ms', '1 s', '2 us'])})", False),
                (f"SINE(freq = {r.choice(['50 Hz', '1 kHz', '0.1'])}, amp = {self.number()})",
                 False),
            ]
        return r.choice(calls)

    def statement(self, in_task: bool = False, extra: tuple[str, ...] = ()) -> str:
        name = self.new(self.rng.choice(["x", "sig", "y_", "Kt"]))
        kind = self.rng.randrange(4)
        if kind == 0:
            line, is_bool = f"{name} = {self.real(0, extra)}", False
        elif kind == 1:
            line, is_bool = f"{name} = {self.cond(0, extra)}", True
        else:
            call, is_bool = self.block(name, in_task)
            line = f"{name} = {call}"
        (self.bools if is_bool else self.reals).append(name)
        return line


def _subsystem(rng: random.Random, name: str) -> tuple[list[str], list[str], list[str]]:
    """A subsystem's lines, its inputs and its outputs (reals)."""
    s = _Scope(rng, True)
    inputs = [s.new("in_") for _ in range(rng.randint(1, 2))]
    s.reals += inputs
    pnames = [s.new("k") for _ in range(rng.randint(0, 2))]
    body = [f"param {', '.join(f'{p} = {s.number()}' for p in pnames)}"] if pnames else []
    s.params += pnames
    body += [s.statement() for _ in range(rng.randint(1, 5))]
    outputs = rng.sample(s.reals, min(len(s.reals), rng.randint(1, 2)))
    head = [f"subsystem {name}", f"input {', '.join(inputs)}", f"output {', '.join(outputs)}"]
    return [*head, *body, "end"], inputs, outputs


def gen_grammar(rng: random.Random) -> Case:
    """A small diagram that should be accepted: it reads only names defined before (or its own,
    through a state), keeps types and dimensions right, and its statements are shuffled."""
    out: list[str] = []
    subs = []
    for i in range(rng.randint(0, 2)):
        lines, inputs, outputs = _subsystem(rng, f"sub{i}")
        out += lines + [""]
        subs.append((f"sub{i}", inputs, outputs))
    s = _Scope(rng, False)
    frame = rng.choice(["100 us", "1 ms", "1 / fs"])
    head = ["diagram fuzz"]
    if frame == "1 / fs" or rng.random() < 0.5:
        head.append("param fs = 10 kHz")
    head.append(f"frame {frame}")
    if rng.random() < 0.6:
        head.append(f"method {rng.choice(['euler', 'ab2', 'rk2', 'rk4'])}")
    plain = [s.new("p") for _ in range(rng.randint(0, 3))]
    if plain:
        s.lines.append([f"param {', '.join(f'{p} = {s.number()}' for p in plain)}"])
        s.params += plain
    if rng.random() < 0.5:  # parameters with units, checked against each other
        s.lines.append(["param m_ = 1500 g, g_ = 9.81 m/s^2, w_ = m_ * g_, t_on = 2 * t_h, "
                        "t_h = 2 ms, sp = 800 rpm, f_ = sp / (1 rev) * 2"])
        # (a number: the random expressions it joins may not be dimensionally sound)
        s.lines.append(["on_ = STEP(at = t_on, to = w_ / 2 / 1 N)"])
        s.reals.append("on_")
    for _ in range(rng.randint(1, 8)):
        what = rng.randrange(10)
        if what < 5:
            s.lines.append([s.statement()])
        elif what == 5 and subs:
            sub, inputs, outputs = rng.choice(subs)
            inst = s.new("inst")
            args = ", ".join(s.real() for _ in inputs)
            s.lines.append([f"{inst} = {sub}({args})"])
            s.reals += [inst] if len(outputs) == 1 else [f"{inst}.{o}" for o in outputs]
        elif what == 6:
            k, y, n = s.new("k"), s.new("rep"), rng.randint(0, 5)
            body = (f"{y}[{k}] = LAG({s.real()}, 10 ms * ({k} + 1))" if rng.random() < 0.5
                    else f"{y}[{k}] = {s.real()} * {k}")
            fold = s.new("fold")
            s.lines.append([f"for {k} in 0..{n}", body, "end",
                            f"{fold} = {rng.choice(['sum', 'mean', 'min', 'max'])}({y}[*])"])
            s.reals += [fold, f"{y}[{rng.randint(0, n)}]"]
        elif what == 7:
            period = rng.choice(["1 ms", "10 frames", "5 frames offset 2 frames",
                                 "2 ms offset 1 ms"])
            lines = [s.statement(in_task=True) for _ in range(rng.randint(1, 3))]
            s.lines.append([f"every {period}", *lines, "end"])
        elif what == 8 and s.bools:
            event = f"on {rng.choice(['rise', 'fall'])}({rng.choice(s.bools)})"  # before its body
            lines = [s.statement(in_task=True, extra=("frac",)) for _ in range(rng.randint(1, 3))]
            s.lines.append([event, *lines, "end"])
        else:
            th = s.new("theta")
            s.lines.append([f"{th} = INT(1500 rpm, wrap = 720 deg)"])
            lines = [s.statement(in_task=True, extra=("frac",)) for _ in range(rng.randint(1, 2))]
            s.lines.append([f"on cross({th}, {rng.randint(0, 719)} deg, wrap = 720 deg"
                            f"{rng.choice(['', ', dir = up', ', dir = down'])})", *lines, "end"])
            s.reals.append(th)
    logged = [n for n in s.reals + s.bools if "." not in n]
    if logged and rng.random() < 0.8:
        s.lines.append([f"log {', '.join(rng.sample(logged, min(len(logged), 4)))}"])
    rng.shuffle(s.lines)  # statement order is free
    body = [line for group in s.lines for line in group]
    ind = rng.choice(["  ", "    ", "\t", ""])
    text = "\n".join(out + head + [ind + line for line in body] + ["end", ""])
    name = "models/examples/fuzz_gen.blk"
    return Case("diagram", "grammar", name, ((name, text.encode()),), ("models/examples",))


# ---- mutations of real files

BLK_SEEDS = sorted(str(p.relative_to(ROOT)) for d in ("models/examples", "controllers",
                                                      "models/engine")
                   for p in (ROOT / d).glob("*.blk"))
IMPORTED = {"models/engine/engine4.blk": ["models/engine/parts.blk", "models/engine/cylinder.blk"],
            "controllers/engine_ctl.blk": ["controllers/combustion.blk"],
            "models/examples/dc_motor.blk": ["models/examples/pi_lib.blk"]}
# the engine files take about 0.3 s a check: drawn less often, to keep the rate up
_WEIGHT = {"models/engine/engine4.blk": 0.3, "controllers/engine_ctl.blk": 0.5}


def gen_blk_mutation(rng: random.Random) -> Case:
    if rng.random() < 0.2:
        base = gen_grammar(rng)
        entry, fuzzed, text = base.entry, base.entry, base.main.decode()
    else:
        weights = [_WEIGHT.get(s, 1.0) for s in BLK_SEEDS]
        entry = rng.choices(BLK_SEEDS, weights)[0]
        fuzzed = entry
        if entry in IMPORTED and rng.random() < 0.3:  # the error is in an imported file
            fuzzed = rng.choice(IMPORTED[entry])
        text = (ROOT / fuzzed).read_text()
    data, ops = mutate(rng, text, VOCAB, rng.choice([1, 1, 2, 3, 5]))
    support = (str(Path(entry).parent),)
    return Case("diagram", f"{fuzzed}:{ops}", entry, ((fuzzed, data),), support)


# ---- YAML: scenarios and channel maps

# written into the dumped YAML as they are (PyYAML would quote them, or cannot write them)
RAW = {"@big": "9" * 5000, "@huge": "1.0e+400", "@tiny": "-1.0e+400", "@alias": "&a [*a]",
       "@octal": "0o777777777777777777777", "@hex": "0x" + "f" * 3000, "@sexa": "190:20:30",
       "@tag": "!!python/name:os.system", "@binary": "!!binary AAAA", "@set": "!!set {a}",
       # nesting near and past what PyYAML's recursive composer follows
       **{f"@deep{n}": "[" * n + "]" * n for n in (50, 990, 1100)}}
WEIRD = [None, "", [], {}, float("inf"), float("nan"), 10**400, -1, 0, "nan", True, "60 km",
         "1e400 s", "9" * 5000, *RAW, *RAW, {"a": 1}, [[[[1]]]], "../../../../etc/passwd",
         "/dev/zero", "\x00", "-5 s", "0 s", 2**53 + 1, "2^53 frames", "100 rpm", 1.5, [1, -1],
         "x" * 10_000, "plant.\u202e", "ctl.nope[*]", "[*]", "udp", "shm", "sim", "hw",
         [["a", "b"]], "deg", "60s", " ", "AI64", "DO999999999999999999999", "AI-1", "ai0"]


def _weird(rng: random.Random):
    return rng.choice(WEIRD)


def _mutate_tree(rng: random.Random, tree, count: int) -> list[str]:
    """Change `count` values or keys of a YAML tree in place."""
    done = []
    for _ in range(count):
        holders, node = [], tree
        while isinstance(node, dict | list) and node:  # walk down to a random container
            holders.append(node)
            node = rng.choice(list(node.values()) if isinstance(node, dict) else node)
            if rng.random() < 0.4:
                break
        if not holders:
            continue
        c = rng.choice(holders)
        key = rng.choice(list(c)) if isinstance(c, dict) else rng.randrange(len(c))
        op = rng.choice(["value", "value", "delete", "rename", "add"])
        if op == "value" or (op == "rename" and isinstance(c, list)):
            c[key] = _weird(rng)
        elif op == "delete":
            del c[key]
        elif op == "rename":
            k = str(key)
            c[rng.choice([k + "s", k[:-1], k.upper(), 7, None, True, k + "\u0301"])] = c.pop(key)
        elif isinstance(c, dict):
            c[rng.choice(["unknown", "plant", "frame", "gain", "AI0", "DO3", "link", "<<"])] = \
                _weird(rng)
        else:
            c.append(_weird(rng))
        done.append(op)
    return done


def _yaml_case(rng: random.Random, kind: str, seed_text: str, seed: str, rel: str,
               support: tuple[str, ...]) -> Case:
    ops = "text"
    text = seed_text
    if rng.random() < 0.8:  # values and keys, through the YAML tree
        tree = yaml.safe_load(seed_text)
        ops = "+".join(_mutate_tree(rng, tree, rng.choice([1, 1, 2, 3])))
        try:
            text = yaml.safe_dump(tree, sort_keys=False, allow_unicode=True, width=100)
        except (yaml.YAMLError, ValueError, RecursionError):
            text = seed_text
        for key, raw in RAW.items():
            text = text.replace(f"'{key}'", raw).replace(key, raw)
    data = text.encode("utf-8", errors="surrogatepass")
    if rng.random() < 0.35:  # and the text itself
        vocab = YAML_VOCAB + PUNCT + NUMBERS + SPECIAL[:12]
        data, more = mutate(rng, text, vocab, rng.randint(1, 3))
        ops += "+" + more
    return Case(kind, f"{seed}:{ops}", rel, ((rel, data),), support)


SCENARIO_SEEDS = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "scenarios").glob("*.yaml"))
# what the scenarios name, copied so that their relative paths resolve
SCENARIO_SUPPORT = ("models/engine", "controllers", "scenarios")


def gen_scenario(rng: random.Random) -> Case:
    seed = rng.choice(SCENARIO_SEEDS)
    text = (ROOT / seed).read_text()
    if rng.random() < 0.2:  # a hardware backend, where 'link' is allowed
        text = text.replace("backend: sim", f"backend: {rng.choice(['udp', 'shm'])}\nlink: "
                            "{timeout: 100 ms, watchdog: 10, realtime: false}").replace(
            "disconnect:", "# disconnect:")
    rel = str(Path(seed).parent / "fuzz.yaml")
    return _yaml_case(rng, "scenario", text, seed, rel, SCENARIO_SUPPORT)


# the example of docs/io.md: there is no channel map file in the repository
MAP_DOC = """unit: rig-a
inputs:
  AI0: {from: AI3, gain: 1.02, offset: -0.01}
  DI0: {from: DI5, invert: true}
outputs:
  AO0: {to: AO2, gain: 0.5}
  DO0: {to: DO7}
"""


def _channel(rng: random.Random, kinds: str) -> str:
    if rng.random() < 0.1:
        return rng.choice(["AI64", "DO64", "AI01", "A0", "AI 1", "ai3", "AI-0", "DI1e1", "AO"])
    return f"{rng.choice(kinds.split())}{rng.randrange(64)}"


def gen_channel_map(rng: random.Random) -> Case:
    if rng.random() < 0.3:
        text = MAP_DOC
    else:
        tree: dict = {"unit": rng.choice(["rig-a", "bench 2", ""])}
        for section, own, target in (("inputs", "AI DI", "from"), ("outputs", "AO DO", "to")):
            entries = {}
            for _ in range(rng.randint(0, 4)):
                ch = _channel(rng, own)
                entry = {target: _channel(rng, ch[:2] if ch[:2] in own else own)}
                if ch.startswith("A") and rng.random() < 0.6:
                    entry["gain"] = rng.choice([1.02, -2, 0.5, 1e-300])
                    if rng.random() < 0.5:
                        entry["offset"] = rng.choice([0, -0.01, 3])
                elif rng.random() < 0.5:
                    entry["invert"] = rng.choice([True, False])
                entries[ch] = entry
            tree[section] = entries
        text = yaml.safe_dump(tree, sort_keys=False, default_flow_style=rng.random() < 0.3)
    return _yaml_case(rng, "channel_map", text, "channel_map", "maps/fuzz.yaml", ())


GENERATORS = {"grammar": gen_grammar, "blk_mutation": gen_blk_mutation,
              "scenario": gen_scenario, "channel_map": gen_channel_map}
