"""Text -> AST. The only module that touches lark; lark's positions become `Span`s here."""

from __future__ import annotations

from pathlib import Path

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import (
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
    VisitError,
)

from ..errors import BlockcError, Note, SourceText, Span, clip, did_you_mean
from ..limits import MAX_NESTING, MAX_OPERATORS, LimitError
from . import ast
from .source import read_text

__all__ = ["parse_text", "parse_file"]

_KEYWORDS = {"diagram", "subsystem", "end", "import", "frame", "method", "param", "input",
             "output", "log", "and", "or", "not", "true", "false"}
# Words that begin a statement or a task only where one begins (grammar.lark)
_CONTEXT_KEYWORDS = {"every", "offset", "on", "for", "in"}
_BRACKETS_OPEN = {"LPAR", "LSQB"}
# what makes a statement's tree deeper: each operator (a list or a call's arguments are flat)
_COUNTED = {"ADD_OP", "MUL_OP", "POW_OP", "CMP_OP", "AND", "OR", "NOT"}
_BRACKETS_CLOSE = {"RPAR", "RSQB"}


class _DropNewlinesInBrackets:
    """Postlexer: a newline inside ( ) or [ ] continues the statement; a keyword glued to the
    word after it (`diagramd`, `endx`) is an error, not the keyword and a name."""

    always_accept = ("_NL",)

    def __init__(self) -> None:
        self.open: list[Token] = []  # brackets still open (for the syntax error's note)

    def process(self, stream):
        self.open = []
        dropped_newline = False
        prev: Token | None = None
        operators = 0  # in the statement so far
        for tok in stream:
            if tok.type in _COUNTED:
                operators += 1
                if operators > MAX_OPERATORS:
                    raise _TooLong(tok, f"a statement has at most {MAX_OPERATORS} operators "
                                        "(docs/language.md, \"Limits\"): split it")
            elif tok.type == "_NL" and not self.open:
                operators = 0
            if prev is not None and _is_keyword(prev) and tok.start_pos == prev.end_pos and \
                    (tok.value[:1].isalnum() or tok.value[:1] == "_"):
                raise _GluedWord(prev, tok)
            prev = tok
            if tok.type in _BRACKETS_OPEN:
                self.open.append(tok)
                if len(self.open) > MAX_NESTING:
                    raise _TooLong(tok, f"brackets nest at most {MAX_NESTING} deep "
                                        "(docs/language.md, \"Limits\")")
            elif tok.type in _BRACKETS_CLOSE:
                if self.open:
                    self.open.pop()
            elif tok.type == "_NL" and self.open:
                dropped_newline = True
                continue
            elif tok.type == "UNIT" and dropped_newline:
                # A unit belongs on its number's line: this is a name after a broken line.
                raise _NameAfterNewline(tok)
            dropped_newline = False
            yield tok


def _is_keyword(tok: Token) -> bool:
    return tok.type != "NAME" and tok.value in _KEYWORDS | _CONTEXT_KEYWORDS


class _TooLong(Exception):
    def __init__(self, tok: Token, message: str):
        super().__init__(message)
        self.token, self.message = tok, message


class _GluedWord(Exception):
    def __init__(self, keyword: Token, rest: Token):
        super().__init__(keyword.value + rest.value)
        self.keyword, self.rest = keyword, rest


class _NameAfterNewline(Exception):
    def __init__(self, tok: Token):
        super().__init__(tok.value)
        self.token = tok


_PARSER: Lark | None = None
_POSTLEX = _DropNewlinesInBrackets()


def _parser() -> Lark:
    global _PARSER
    if _PARSER is None:
        _PARSER = Lark.open(
            "grammar.lark",
            rel_to=__file__,
            parser="lalr",
            propagate_positions=True,
            postlex=_POSTLEX,
            maybe_placeholders=False,
            cache=True,
        )
    return _PARSER


_TOKEN_NAMES = {
    "NAME": "a name", "NUMBER": "a number", "UNIT": "a unit", "STRING": "a string",
    "_NL": "end of line", "LPAR": "'('", "RPAR": "')'", "LSQB": "'['", "RSQB": "']'",
    "COMMA": "','", "EQUAL": "'='", "DOT": "'.'", "CMP_OP": "a comparison",
    "ADD_OP": "'+' or '-'", "MUL_OP": "'*' or '/'", "POW_OP": "'^'", "$END": "end of file",
}


def _describe_expected(expected: set[str]) -> str:
    names = set()
    for t in expected:
        if t in _TOKEN_NAMES:
            names.add(_TOKEN_NAMES[t])
        elif t.isupper():
            names.add(f"'{t.lower()}'")
        else:
            names.add(t)
    return ", ".join(sorted(names))


def _describe_token(tok: Token) -> str:
    if tok.type == "_NL":
        return "end of line"
    if tok.type == "$END":
        return "end of file"
    return f"'{tok.value}'"


def parse_file(path: str | Path, span: Span | None = None) -> ast.SourceFile:
    return parse_text(read_text(path, "diagram file", span), str(path))


def parse_text(text: str, file: str = "<string>") -> ast.SourceFile:
    SourceText.register(file, text)
    if not text.endswith("\n"):
        text += "\n"
    try:
        tree = _parser().parse(text)
    except (UnexpectedInput, _NameAfterNewline, _GluedWord, _TooLong) as exc:
        inside = _POSTLEX.open[-1].type if _POSTLEX.open else None
        if isinstance(exc, _TooLong):
            raise LimitError(exc.message, _tspan(file, exc.token)) from None
        if isinstance(exc, _GluedWord):
            word = exc.keyword.value + exc.rest.value
            raise BlockcError(
                f"unexpected '{clip(word)}': '{exc.keyword.value}' is a keyword; put a space "
                "after it, or choose another name", Span(file, exc.keyword.line,
                                                         exc.keyword.column, exc.rest.end_line,
                                                         exc.rest.end_column)) from None
        err = (_syntax_error(exc, file, inside) if isinstance(exc, UnexpectedInput)
               else BlockcError(f"unexpected '{exc.token.value}'", _tspan(file, exc.token)))
        if _POSTLEX.open:
            tok = _POSTLEX.open[-1]
            err.notes.append(Note(f"inside the '{tok.value}' opened here (is a closing bracket "
                                  "missing?)", _tspan(file, tok)))
        raise err from None
    try:
        return _ToAst(file).transform(tree)
    except VisitError as exc:  # lark wraps what a rule raised: ours is the user's error
        if isinstance(exc.orig_exc, (BlockcError, RecursionError)):
            raise exc.orig_exc from None  # a RecursionError is retried on a deep stack (limits)
        raise


def _syntax_error(exc: UnexpectedInput, file: str, inside: str | None = None) -> BlockcError:
    line, col = max(exc.line, 1), max(exc.column, 1)
    if isinstance(exc, UnexpectedToken):
        tok = exc.token
        expected = {e for e in exc.expected if not e.startswith("__")}
        if inside is not None:  # a newline cannot end anything inside brackets
            expected -= {"_NL", "RSQB" if inside == "LPAR" else "RPAR"}
        if tok.type == "$END":
            msg = f"unexpected end of file; expected {_describe_expected(expected)}"
        else:
            msg = f"unexpected {_describe_token(tok)}; expected {_describe_expected(expected)}"
        if "NAME" in expected and tok.value in _KEYWORDS:
            msg = (f"unexpected '{tok.value}': '{tok.value}' is a reserved word, not a name; "
                   f"expected {_describe_expected(expected)}")
        width = len(tok.value) if tok.type not in ("_NL", "$END") else 1
        if tok.type == "_NL":  # point just after the last token of the line, not at the next line
            line, col = tok.line, tok.column
        return BlockcError(msg, Span(file, line, col, line, col + width))
    if isinstance(exc, UnexpectedCharacters):
        ch = exc.char
        expected = _describe_expected(set(exc.allowed or ())) if exc.allowed else ""
        msg = f"unexpected character {ch!r}" + (f"; expected {expected}" if expected else "")
        return BlockcError(msg, Span(file, line, col, line, col + 1))
    if isinstance(exc, UnexpectedEOF):
        expected = _describe_expected(set(exc.expected))
        return BlockcError(f"unexpected end of file; expected {expected}", Span(file, line, col))
    return BlockcError(f"syntax error: {exc}", Span(file, line, col))


def _span(file: str, meta) -> Span:
    return Span(file, meta.line, meta.column, meta.end_line, meta.end_column)


def _tspan(file: str, tok: Token) -> Span:
    return Span(file, tok.line, tok.column, tok.end_line, tok.end_column)


@v_args(meta=True)
class _ToAst(Transformer):
    def __init__(self, file: str):
        super().__init__()
        self.file = file

    def _s(self, meta) -> Span:
        return _span(self.file, meta)

    # ---- file structure
    def start(self, meta, items):
        sf = ast.SourceFile(self.file)
        seen: ast.UnitsStmt | None = None
        for it in items:
            if isinstance(it, ast.UnitsStmt):
                if seen is not None:
                    raise BlockcError("a file says how its units are checked once (`units "
                                      f"{seen.mode}` is above)", it.span)
                if sf.imports or sf.definitions:  # (it is the file's, not what follows it)
                    raise BlockcError(f"`units {it.mode}` goes above the file's imports and "
                                      "definitions", it.span)
                seen, sf.units = it, it.mode
                continue
            (sf.imports if isinstance(it, ast.Import) else sf.definitions).append(it)
        return sf

    def units_stmt(self, meta, children):
        (tok,) = children
        if tok.value not in ast.UNIT_CHECKS:
            raise BlockcError(f"units must be one of {', '.join(ast.UNIT_CHECKS)}, got "
                              f"'{clip(tok.value)}'{did_you_mean(tok.value, ast.UNIT_CHECKS)}",
                              _tspan(self.file, tok))
        return ast.UnitsStmt(tok.value, _tspan(self.file, tok))

    def import_stmt(self, meta, children):
        (tok,) = children
        return ast.Import(tok.value[1:-1], _tspan(self.file, tok))

    def _definition(self, kind, meta, children):
        name, body = children
        return ast.Definition(kind, name.value, _tspan(self.file, name), tuple(body), self._s(meta),
                        self.file)

    def diagram(self, meta, children):
        return self._definition("diagram", meta, children)

    def subsystem(self, meta, children):
        return self._definition("subsystem", meta, children)

    def body(self, meta, children):
        return list(children)

    # ---- statements
    def frame_stmt(self, meta, children):
        return ast.FrameStmt(self._s(meta), children[0])

    def method_stmt(self, meta, children):
        (tok,) = children
        return ast.MethodStmt(self._s(meta), tok.value, _tspan(self.file, tok))

    def param_def(self, meta, children):
        name, value, unit = (*children, None)[:3]
        return ast.ParamDef(name.value, value, _tspan(self.file, name),
                            None if unit is None else (unit.value, _tspan(self.file, unit)))

    def param_stmt(self, meta, children):
        return ast.ParamStmt(self._s(meta), tuple(children))

    def _ports(self, kind, meta, children):
        return ast.PortStmt(self._s(meta), kind,
                            tuple((t.value, _tspan(self.file, t)) for t in children))

    def input_stmt(self, meta, children):
        return self._ports("input", meta, children)

    def output_stmt(self, meta, children):
        return self._ports("output", meta, children)

    def log_stmt(self, meta, children):
        return ast.LogStmt(self._s(meta), tuple(e for e, _ in children),
                           tuple(u for _, u in children))

    def log_item(self, meta, children):
        expr, unit = (*children, None)[:2]
        return expr, None if unit is None else (unit.value, _tspan(self.file, unit))

    def every_stmt(self, meta, children):
        period, offset, body = children if len(children) == 3 else (children[0], None,
                                                                       children[-1])
        return ast.TaskStmt(self._s(meta), "every", period, offset, tuple(body))

    def on_stmt(self, meta, children):
        trigger, body = children
        return ast.TaskStmt(self._s(meta), "on", trigger, None, tuple(body))

    def assign(self, meta, children):
        name, value = children
        return ast.Assign(self._s(meta), name.value, _tspan(self.file, name), value)

    def indexed_assign(self, meta, children):
        name, index, value = children
        return ast.Assign(self._s(meta), name.value, _tspan(self.file, name), value, index)

    def for_stmt(self, meta, children):
        var, lo, hi, body = children
        return ast.ForStmt(self._s(meta), var.value, _tspan(self.file, var), lo, hi, tuple(body))

    # ---- expressions
    def or_op(self, meta, c):
        return ast.BinOp(self._s(meta), "or", c[0], c[1])

    def and_op(self, meta, c):
        return ast.BinOp(self._s(meta), "and", c[0], c[1])

    def not_op(self, meta, c):
        return ast.UnaryOp(self._s(meta), "not", c[0])

    def compare_op(self, meta, c):
        return ast.BinOp(self._s(meta), c[1].value, c[0], c[2])

    def binary_op(self, meta, c):
        return ast.BinOp(self._s(meta), c[1].value, c[0], c[2])

    def unary_op(self, meta, c):
        return ast.UnaryOp(self._s(meta), c[0].value, c[1])

    def stated(self, meta, c):
        return ast.Stated(self._s(meta), c[0], c[1].value, _tspan(self.file, c[1]))

    def member(self, meta, c):
        return ast.Member(self._s(meta), c[0], c[1].value)

    def index(self, meta, c):
        return ast.Index(self._s(meta), c[0], c[1])

    def index_all(self, meta, c):
        if c[1].value != "*":
            raise BlockcError(f"unexpected '{c[1].value}' in brackets; write name[*] for every "
                              "instance or name[i] for one", _tspan(self.file, c[1]))
        return ast.Index(self._s(meta), c[0], None)

    def call(self, meta, c):
        name = c[0]
        args = tuple(c[1]) if len(c) > 1 else ()
        return ast.Call(self._s(meta), name.value, args, _tspan(self.file, name))

    def log_call(self, meta, c):
        args = tuple(c[0]) if c else ()
        span = self._s(meta)
        return ast.Call(span, "log", args, Span(self.file, span.line, span.col, span.line,
                                                span.col + 3))

    def args(self, meta, c):
        return [a if isinstance(a, ast.Arg) else ast.Arg(None, a, a.span) for a in c]

    def kwarg(self, meta, c):
        name, value = c
        return ast.Arg(name.value, value, self._s(meta))

    def number(self, meta, c):
        return ast.Number(self._s(meta), float(c[0].value))

    def quantity(self, meta, c):
        return ast.Number(self._s(meta), float(c[0].value), c[1].value)

    def name(self, meta, c):
        return ast.Name(self._s(meta), c[0].value)

    def string(self, meta, c):
        return ast.String(self._s(meta), c[0].value[1:-1])

    def true(self, meta, c):
        return ast.Bool(self._s(meta), True)

    def false(self, meta, c):
        return ast.Bool(self._s(meta), False)

    def array(self, meta, c):
        return ast.Array(self._s(meta), tuple(c))
