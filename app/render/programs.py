"""The shading programs, compiled once per (mode, defines) and cached.

Shading mode names where lighting is evaluated; the reflectance model
(shaders/lighting.glsl) is the same in all three. The defines come from the
scene's structure (app/render/variants.py); `variant` takes a ProgramKey directly.
"""

import json
import time
from pathlib import Path

import moderngl
import numpy as np

from app.errors import ShadelabError
from app.render.shader_source import ShaderCompileError, ShaderSource, load_source
from app.render.variants import ProgramKey as VariantKey
from app.resources import shader_dir as default_shader_dir

# File suffix of each stage in a dump, as the sources on disk are named.
_STAGE_SUFFIX = {"vertex_shader": "vert", "geometry_shader": "geom", "fragment_shader": "frag"}

# The stages of each shading mode: where the lighting equation runs differs.
STAGES: dict[str, dict[str, str]] = {
    "flat": {"vertex_shader": "flat.vert", "geometry_shader": "flat.geom",
             "fragment_shader": "flat.frag"},
    "gouraud": {"vertex_shader": "gouraud.vert", "fragment_shader": "gouraud.frag"},
    "phong": {"vertex_shader": "phong.vert", "fragment_shader": "phong.frag"},
}

ProgramKey = tuple[str, tuple[tuple[str, object], ...]]


def program_key(mode: str, defines: dict[str, object] | None = None) -> ProgramKey:
    """Hashable cache key: the mode plus its sorted defines."""
    return mode, tuple(sorted((defines or {}).items()))


class ProgramLibrary:
    """Compiles programs on first use and keeps them; counts compilations."""

    def __init__(self, ctx: moderngl.Context, shader_dir: Path | None = None) -> None:
        self.ctx = ctx
        self.shader_dir = Path(shader_dir) if shader_dir else default_shader_dir()
        self.programs: dict[ProgramKey, moderngl.Program] = {}
        self.sources: dict[ProgramKey, dict[str, ShaderSource]] = {}
        self.compile_count = 0
        self.compile_seconds = 0.0  # ctx.program() wall time (a driver may defer work to first draw)
        self.variant_keys: dict[ProgramKey, VariantKey] = {}

    def get(self, mode: str, defines: dict[str, object] | None = None) -> moderngl.Program:
        """The program for this mode and defines, compiling it the first time."""
        key = program_key(mode, defines)
        if key not in self.programs:
            self.programs[key] = self._compile(key)
        return self.programs[key]

    def variant(self, key: VariantKey) -> moderngl.Program:
        """The program of a scene-structure key (app.render.variants), compiling it the first time."""
        program = self.get(key.mode, key.defines())
        self.variant_keys.setdefault(program_key(key.mode, key.defines()), key)
        return program

    def _compile(self, key: ProgramKey) -> moderngl.Program:
        mode, defines = key
        sources = {stage: load_source(self.shader_dir, name, dict(defines))
                   for stage, name in STAGES[mode].items()}
        start = time.perf_counter()
        try:
            program = self.ctx.program(**{stage: s.text for stage, s in sources.items()})
        except moderngl.Error as exc:
            raise ShaderCompileError(_describe(str(exc), sources)) from None
        self.compile_seconds += time.perf_counter() - start
        self.compile_count += 1
        self.sources[key] = sources
        return program

    def reload(self) -> None:
        """Recompile every cached program from disk; on error keep the old ones and raise."""
        fresh = {key: self._compile(key) for key in self.programs}
        for program in self.programs.values():
            program.release()
        self.programs = fresh

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs.clear()

    def dump(self, directory: Path, overwrite: bool = False) -> list[Path]:
        """Write the final GLSL of every compiled program, each headed by its cache key.

        One file per stage (`phong-1d-0p-0s-spec-2-sided-float32.frag`) and an
        `index.json` mapping each program's key to its files. Existing files are
        refused unless `overwrite`, before anything is written.
        """
        directory = Path(directory)
        files: dict[Path, str] = {}
        index = []
        for key, sources in self.sources.items():
            stem = self._stem(key)
            header = f"// shadelab program key: {self._describe_key(key)}\n"
            names = {}
            for stage, src in sources.items():
                path = directory / f"{stem}.{_STAGE_SUFFIX[stage]}"
                files[path] = header + src.text + "\n"  # a comment may precede #version
                names[_STAGE_SUFFIX[stage]] = path.name
            index.append({"key": self._describe_key(key), "mode": key[0],
                          "defines": dict(key[1]), "files": names})
        files[directory / "index.json"] = json.dumps(index, indent=2) + "\n"
        clash = [str(p) for p in files if p.exists()] if not overwrite else []
        if clash:
            raise ShadelabError(f"{clash[0]}: already exists (use --force to overwrite)")
        directory.mkdir(parents=True, exist_ok=True)
        for path, text in files.items():
            path.write_text(text)
        return list(files)

    def _stem(self, key: ProgramKey) -> str:
        variant = self.variant_keys.get(key)
        if variant is not None:
            return variant.slug
        return "-".join([key[0], *(f"{n}{v}" for n, v in key[1])])

    def _describe_key(self, key: ProgramKey) -> str:
        variant = self.variant_keys.get(key)
        return repr(variant) if variant is not None else repr(key)


def _describe(message: str, sources: dict[str, ShaderSource]) -> str:
    """First error line of the driver's log, with file:line instead of string:line."""
    stage_names = {"vertex_shader": "vertex", "geometry_shader": "geometry",
                   "fragment_shader": "fragment"}
    lines = [ln.strip() for ln in message.splitlines() if ln.strip()]
    stage = next((s for s, label in stage_names.items() if any(label in ln.lower() for ln in lines)),
                 None)
    detail = next((ln for ln in lines if "error" in ln.lower() and ln[:1].isdigit()),
                  lines[-1] if lines else "unknown error")
    if stage in sources:
        return sources[stage].locate(detail)
    for src in sources.values():  # link errors name no stage: try each mapping
        located = src.locate(detail)
        if located != detail:
            return located
    return detail


def set_uniform(program: moderngl.Program, name: str, value: object) -> None:
    """Set a uniform if the program really has it (unused ones are optimised away)."""
    if name not in program:
        return
    if isinstance(value, np.ndarray):
        if value.shape in ((4, 4), (3, 3)):
            value = value.T  # moderngl takes matrices column-major
        value = tuple(float(x) for x in value.astype(np.float32).ravel())
    program[name].value = value
