"""GLSL source handling as plain string functions: ``#include`` resolution and log mapping.

No GL context is needed for anything here, so the include machinery is unit-testable.

``#include "lib/lighting.glsl"`` is searched for first beside the including file, then in each
search path in order. Every file is included at most once per shader (include-once); a file that
includes itself through a chain is an error naming the chain. The output carries ``#line``
directives so compiler messages can be mapped back to ``file:line``.

Some drivers (Mesa among them) print source-string number 0 whatever ``#line`` said, so the file
index is also encoded into the line number itself: file ``i`` (0 = the stage's own file) line ``n``
is emitted as ``#line (i * LINE_BASE + n) i``. :func:`map_log` decodes both forms.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from bumptool.errors import InputError

LINE_BASE = 100_000

_INCLUDE = re.compile(r'^\s*#\s*include\s+(?:"([^"]+)"|<([^>]+)>)\s*(?://.*)?$')
_VERSION = re.compile(r"^\s*#\s*version\b")
_PRAGMA_ONCE = re.compile(r"^\s*#\s*pragma\s+once\s*$")


class GLSLError(InputError):
    """A shader source problem (missing include, cycle, compile error) naming file:line."""


@dataclass
class ShaderSource:
    """A preprocessed shader stage: the text to compile and the files it was built from."""

    text: str
    files: list[Path] = field(default_factory=list)  # index i is source string i

    def location(self, emitted_line: int, source_index: int | None = None) -> tuple[Path, int]:
        """The (file, line) of a line number as the compiler reports it for this source."""
        index, line = divmod(emitted_line, LINE_BASE)
        if index == 0 and source_index:
            index = source_index
        if 0 <= index < len(self.files):
            return self.files[index], line
        return (self.files[0] if self.files else Path("<shader>")), emitted_line


def _line_directive(index: int, line: int) -> str:
    return f"#line {index * LINE_BASE + line} {index}"


def _find_include(name: str, including: Path, search_paths: Sequence[Path]) -> Path | None:
    for folder in (including.parent, *search_paths):
        candidate = Path(folder) / name
        if candidate.is_file():
            return candidate.resolve()
    return None


def preprocess_string(
    text: str,
    path: str | Path = "<string>",
    search_paths: Sequence[str | Path] = (),
    defines: Mapping[str, object] | None = None,
) -> ShaderSource:
    """Resolve the ``#include`` lines of ``text`` (the contents of ``path``).

    ``defines`` become ``#define NAME VALUE`` lines right after ``#version`` (which must be the
    first directive of the stage file; included files must not have one). Raises
    :class:`GLSLError` naming ``file:line`` for a missing include, an include cycle, or a
    ``#version`` inside an included file.
    """
    path = Path(path)
    try:
        root = path.resolve()
    except OSError:
        root = path
    folders = [Path(p) for p in search_paths]
    files: list[Path] = [root]
    out: list[str] = []
    included: set[Path] = set()
    stack: list[Path] = []

    def emit_file(source: str, file_path: Path, index: int, top: bool) -> None:
        stack.append(file_path)
        lines = source.splitlines()
        start = 0
        if top:
            # The #version line must come first; defines follow it.
            for number, line in enumerate(lines):
                stripped = line.strip()
                if not stripped or stripped.startswith("//"):
                    continue
                if _VERSION.match(line):
                    out.extend(lines[: number + 1])
                    start = number + 1
                break
            for name, value in (defines or {}).items():
                out.append(f"#define {name} {value}" if value is not None else f"#define {name}")
        out.append(_line_directive(index, start + 1))
        for number in range(start, len(lines)):
            line = lines[number]
            match = _INCLUDE.match(line)
            if match is None:
                if not top and _VERSION.match(line):
                    raise GLSLError(
                        f"line {number + 1}: #version is only allowed in a stage file, "
                        "not in an included file",
                        file_path,
                    )
                if _PRAGMA_ONCE.match(line):
                    out.append("")  # include-once is the default; keep the line count
                    continue
                out.append(line)
                continue
            name = match.group(1) or match.group(2)
            found = _find_include(name, file_path, folders)
            if found is None:
                searched = ", ".join(str(f) for f in (file_path.parent, *folders))
                raise GLSLError(
                    f"line {number + 1}: cannot find include \"{name}\" (searched: {searched})",
                    file_path,
                )
            if found in stack:
                chain = " -> ".join(p.name for p in (*stack, found))
                raise GLSLError(f"line {number + 1}: include cycle: {chain}", file_path)
            if found in included:
                out.append(f"// (already included: {name})")
                continue
            included.add(found)
            try:
                child_text = found.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as error:
                raise GLSLError(f"line {number + 1}: cannot read include: {error}", found) from error
            files.append(found)
            child_index = len(files) - 1
            emit_file(child_text, found, child_index, top=False)
            out.append(_line_directive(index, number + 2))
        stack.pop()

    emit_file(text, root, 0, top=True)
    return ShaderSource("\n".join(out) + "\n", files)


def preprocess_file(
    path: str | Path,
    search_paths: Sequence[str | Path] = (),
    defines: Mapping[str, object] | None = None,
) -> ShaderSource:
    """Read a stage file and resolve its includes (see :func:`preprocess_string`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as error:
        raise GLSLError("shader file not found", path) from error
    except (OSError, UnicodeDecodeError) as error:
        raise GLSLError(f"cannot read shader: {error}", path) from error
    return preprocess_string(text, path, search_paths, defines)


# Compiler message forms: Mesa "0:12(5): error", NVIDIA "0(12) : error", AMD/Intel "ERROR: 0:12:".
_LOG_PATTERNS = (
    re.compile(r"(?P<src>\d+):(?P<line>\d+)\((?P<col>\d+)\)"),
    re.compile(r"(?P<src>\d+)\((?P<line>\d+)\)"),
    re.compile(r"(?<![\w.])(?P<src>\d+):(?P<line>\d+)(?=:)"),
)


def _short(path: Path, roots: Sequence[Path]) -> str:
    for root in roots:
        try:
            return str(path.relative_to(root))
        except ValueError:
            continue
    return str(path)


def map_log(log: str, source: ShaderSource, roots: Sequence[str | Path] = ()) -> str:
    """Rewrite the ``string:line`` locations in a compiler log to ``file:line``.

    ``roots`` are folders to show paths relative to (the first that contains the file).
    """
    root_paths = [Path(r).resolve() for r in roots]
    mapped_lines = []
    for line in log.splitlines():
        for pattern in _LOG_PATTERNS:
            match = pattern.search(line)
            if match is None:
                continue
            file_path, number = source.location(int(match.group("line")), int(match.group("src")))
            where = f"{_short(file_path, root_paths)}:{number}"
            if "col" in pattern.groupindex and match.group("col") is not None:
                where += f":{match.group('col')}"
            line = line[: match.start()] + where + line[match.end() :]
            break
        mapped_lines.append(line)
    return "\n".join(mapped_lines)


def first_location(mapped_log: str) -> str | None:
    """The first ``file:line`` of a mapped log (for one-line error summaries), or None."""
    match = re.search(r"([^\s:]+\.(?:glsl|vert|frag|tesc|tese|geom|comp)):(\d+)", mapped_log)
    return f"{match.group(1)}:{match.group(2)}" if match else None


_STAGE_HEADING = re.compile(r"^(vertex|fragment|tess_control|tess_evaluation|geometry)_shader$", re.M)


def map_compile_error(message: str, sources: Mapping[str, ShaderSource], roots: Sequence[str | Path] = ()) -> str:
    """moderngl's "GLSL Compiler failed ... <stage>_shader ==== log" with file:line locations
    (:func:`map_log` per stage, each log headed ``[stage]``); ``sources`` maps each stage name
    (``vertex``, ``fragment``, ...) to its preprocessed source."""
    parts = _STAGE_HEADING.split(message)
    if len(parts) < 3:
        # A linker error: no stage heading; map with the fragment stage's files, best effort.
        source = sources.get("fragment") or next(iter(sources.values()))
        return map_log(message.strip(), source, roots)
    out = []
    for stage, body in zip(parts[1::2], parts[2::2]):
        body = body.strip().lstrip("=").strip()
        stage_source = sources.get(stage)
        mapped = map_log(body, stage_source, roots) if stage_source else body
        out.append(f"[{stage}] {mapped}")
    return "\n".join(out)
