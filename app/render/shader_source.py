"""GLSL sources from shaders/: #include resolved, #defines injected, #line kept.

The files on disk stay plain, readable GLSL. Each included file gets its own
source-string number in `#line` directives, so a driver's error such as
`2:14(7): error: ...` maps back to `lighting.glsl:14`.

`es=True` emits the same text as GLSL ES 3.00 for WebGL2 (`es_text`): `#version 300 es`
and default precision qualifiers in place of `#version 330 core`, the same includes and
defines; nothing else changes, so a browser compiles the very code the renderer does.

Mesa drops the source-string number from semantic errors (it reports
`0:14(7): error: 'x' undeclared` for any file; only syntax errors keep it), so
the line numbers carry the file too: file k's line n is numbered
k * LINE_BLOCK + n, and `locate` decodes either form.
"""

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from app.errors import ShadelabError
from app.files import MIB, SHADER_LIMIT, read_text_input

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
_VERSION = re.compile(r"^\s*#version\b")
# Mesa: "0:12(3): error: ..."; NVIDIA: "0(12) : error ..."; both start with string:line.
_ERROR_LOCATION = re.compile(r"(\d+)[:(](\d+)")
# Bounds of one stage's expansion: the bundled shaders nest 3 deep and expand to ~40 KiB.
MAX_INCLUDE_DEPTH = 16
MAX_EXPANDED_BYTES = 4 * MIB
LINE_BLOCK = 10000  # lines per file in the numbering above; no shader file is that long
ES_VERSION = "#version 300 es"
# WebGL2 has no default float precision in fragment shaders; highp everywhere keeps the
# float32 arithmetic of desktop GL (and uniforms shared by both stages must agree).
ES_PRECISION = "precision highp float;\nprecision highp int;"


class ShaderCompileError(ShadelabError):
    """A shader failed to compile or link; the message names the file and line."""


@dataclass
class ShaderSource:
    """One stage's final text plus the files behind each source-string number."""

    text: str
    files: list[str] = field(default_factory=list)

    def locate(self, driver_message: str) -> str:
        """Rewrite the driver's `N:line` locations as `file:line`."""

        def repl(m: re.Match) -> str:
            index, line = int(m.group(1)), int(m.group(2))
            if line > LINE_BLOCK:  # the line number names the file (see the module docstring)
                index, line = divmod(line, LINE_BLOCK)
            return f"{self.files[index]}:{line}" if index < len(self.files) else m.group(0)

        return _ERROR_LOCATION.sub(repl, driver_message, count=1)


def format_defines(defines: dict[str, object]) -> str:
    """`#define NAME VALUE` lines, sorted so equal dicts give equal text."""
    lines = []
    for name, value in sorted(defines.items()):
        if value is True:
            lines.append(f"#define {name} 1")
        elif value is not False and value is not None:
            lines.append(f"#define {name} {value}")
    return "\n".join(lines)


def load_source(shader_dir: Path, name: str, defines: dict[str, object] | None = None,
                es: bool = False) -> ShaderSource:
    """Read `name` from shader_dir with includes inlined and defines after #version; with
    `es`, as GLSL ES 3.00 (`es_text`). Raises ShaderCompileError for an unreadable file, an
    include cycle, includes nested deeper than MAX_INCLUDE_DEPTH or a text over
    MAX_EXPANDED_BYTES (an include bomb: the viewer's hot reload must stay bounded)."""
    src = ShaderSource(text="")
    src.text = _Expansion(shader_dir, src.files, name).expand(
        name, format_defines(defines or {}), stack=())
    if es:
        src.text = es_text(src.text, name)
    return src


def es_text(text: str, name: str = "shader") -> str:
    """An expanded desktop source (`#version 330 core` first) as GLSL ES 3.00: the version
    line replaced, default precisions after the defines that follow it. Raises
    ShaderCompileError when the source declares another version or none."""
    lines = text.split("\n")
    first = next((i for i, line in enumerate(lines) if _VERSION.match(line)), None)
    if first is None or lines[first].split()[1:] != ["330", "core"]:
        raise ShaderCompileError(f"{name}: GLSL ES needs a '#version 330 core' source")
    lines[first] = ES_VERSION
    after = first + 1
    while after < len(lines) and lines[after].startswith("#define "):
        after += 1
    lines.insert(after, ES_PRECISION)
    return "\n".join(lines)


class _Expansion:
    """One stage's include expansion: each file read once, the nesting and the text bounded."""

    def __init__(self, shader_dir: Path, files: list[str], top: str) -> None:
        self.shader_dir, self.files, self.top = shader_dir, files, top
        self.lines: dict[str, list[str]] = {}
        self.left = MAX_EXPANDED_BYTES

    def expand(self, name: str, defines: str, stack: tuple) -> str:
        if _key(name) in map(_key, stack):
            raise ShaderCompileError(f"{name}: #include cycle through {' -> '.join(stack)}")
        if len(stack) > MAX_INCLUDE_DEPTH:
            raise ShaderCompileError(f"{self.top}: #include nested deeper than "
                                     f"{MAX_INCLUDE_DEPTH} files (at {name})")
        lines = self._read(name, stack)
        index = len(self.files)
        self.files.append(name)
        out = [_line(1, index)] if stack else []  # an included file starts at its own line 1
        for number, line in enumerate(lines, start=1):
            include = _INCLUDE.match(line)
            if include:
                out.append(self.expand(include.group(1), "", stack + (name,)))
                out.append(_line(number + 1, index))
            elif _VERSION.match(line) and not stack:
                out.append(line)
                if defines:
                    out.append(defines)
                out.append(_line(number + 1, index))
            else:
                out.append(line)
        text = "\n".join(out)
        self.left -= len(text)  # counted at every level: an inlined file is counted again
        if self.left < 0:
            raise ShaderCompileError(f"{self.top}: its #includes expand to over "
                                     f"{MAX_EXPANDED_BYTES // MIB} MiB of text")
        return text

    def _read(self, name: str, stack: tuple) -> list[str]:
        if name not in self.lines:
            try:  # regular files only, bounded, UTF-8: the viewer's hot reload must never block
                text = read_text_input(self.shader_dir / name, SHADER_LIMIT, "shader file")
            except ShadelabError as exc:
                where = f"{stack[-1]}: " if stack else ""
                raise ShaderCompileError(f"{where}cannot read shader {exc}") from None
            self.lines[name] = text.splitlines()
        return self.lines[name]


def _key(name: str) -> str:
    """The file an include names, spelled one way (`./a.glsl` and `a.glsl` are one file)."""
    return os.path.normpath(name)


def _line(number: int, index: int) -> str:
    """`#line` for line `number` of file `index`, numbered so the line alone names the file."""
    return f"#line {index * LINE_BLOCK + number} {index}"
