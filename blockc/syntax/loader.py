"""Loading .blk files and their imports; which subsystems each file can see."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import BlockcError, CompileErrors, Note
from . import ast
from .parser import parse_file, parse_text
from .source import check_path

__all__ = ["FileScope", "Loader"]


@dataclass
class FileScope:
    """The definitions of a file and the subsystems it imports (imports are not transitive)."""

    path: str
    source: ast.SourceFile
    subsystems: dict[str, ast.Definition] = field(default_factory=dict)  # own and imported
    own: dict[str, ast.Definition] = field(default_factory=dict)  # defined in this file
    diagrams: list[ast.Definition] = field(default_factory=list)


class Loader:
    """Reads files once each, and their imports."""

    def __init__(self) -> None:
        self._files: dict[str, FileScope] = {}
        self._loading: set[str] = set()
        self._by_file: dict[str, FileScope] = {}

    def files_read(self) -> list[str]:
        """Every file parsed so far (the top file and its imports), as resolved paths."""
        return list(self._files)

    def scopes(self) -> list[FileScope]:
        """Every file loaded so far (a text loaded as a file too)."""
        return list(self._by_file.values())

    def scope_of(self, definition: ast.Definition) -> FileScope:
        return self._by_file[definition.file]

    def load_text(self, text: str, name: str) -> FileScope:
        return self._build(parse_text(text, name), name)

    def load(self, path: str | Path, span=None) -> FileScope:
        key = str(check_path(path, "diagram file", span).resolve())
        if key in self._files:
            return self._files[key]
        if key in self._loading:  # an import cycle: the definitions seen so far are enough
            raise BlockcError(f"import cycle: {path} imports itself (directly or indirectly)", span)
        self._loading.add(key)
        try:
            scope = self._build(parse_file(path, span), str(path))
        finally:
            self._loading.discard(key)
        self._files[key] = scope
        return scope

    def _build(self, sf: ast.SourceFile, file: str) -> FileScope:
        scope = FileScope(file, sf)
        self._by_file[file] = scope
        errors: list[BlockcError] = []
        seen: dict[str, ast.Definition] = {}
        for d in sf.definitions:
            if d.name in seen:
                errors.append(BlockcError(
                    f"'{d.name}' is defined twice in this file", d.name_span,
                    [Note("first defined here", seen[d.name].name_span)]))
                continue
            seen[d.name] = d
            if d.kind == "subsystem":
                scope.subsystems[d.name] = d
                scope.own[d.name] = d
            else:
                scope.diagrams.append(d)
        for imp in sf.imports:
            try:
                target = check_path(imp.path, "diagram file", imp.span)
                if not target.is_absolute():
                    target = Path(file).parent / target
                other = self.load(target, imp.span)
            except BlockcError as exc:
                errors.append(exc)
                continue
            for name, d in other.own.items():  # imports are not transitive
                if name in scope.subsystems and scope.subsystems[name] is not d:
                    errors.append(BlockcError(
                        f"subsystem '{name}' imported from {imp.path} is already defined",
                        imp.span, [Note("the other definition", scope.subsystems[name].name_span)]))
                    continue
                scope.subsystems[name] = d
        if errors:
            raise CompileErrors(errors)
        return scope
