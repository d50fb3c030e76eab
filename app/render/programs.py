"""The one program cache: every GL program, shading or overlay, compiled once per spec.

A program is named by its `ProgramSpec`: the shader file of each stage plus
the #defines written after #version. Equal specs share one compiled program.
The shading programs' specs come from the scene's structure
(app/render/variants.py); the viewer's overlays name their own files.

Every Renderer on a context shares that context's cache for its shader folder
(`ProgramCache.shared`), so adaptive quality's many renderers (an object and
level each) and the viewer's compile each program once. The cache lives as
long as the context object and is held by its renderers: the last `let_go()`
releases its programs, and a later renderer starts a fresh one. A hot reload
(`reload`) swaps the programs for every holder at once.
"""

import json
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import moderngl

from app.outputs import claim_outputs
from app.render.shader_source import ShaderCompileError, ShaderSource, load_source
from app.resources import shader_dir as default_shader_dir

# File suffix of each stage in a dump, as the sources on disk are named.
_STAGE_SUFFIX = {"vertex_shader": "vert", "geometry_shader": "geom", "fragment_shader": "frag"}
_STAGE_LABEL = {"vertex_shader": "vertex", "geometry_shader": "geometry",
                "fragment_shader": "fragment"}


@dataclass(frozen=True)
class ProgramSpec:
    """What a program is compiled from, and the cache's key: (stage files, defines).

    `name` (a dump's file stem), `about` (a dump's header) and `kind` (a dump
    index's "mode") only label the program: they take no part in equality.
    """

    stages: tuple[tuple[str, str], ...]          # (moderngl stage keyword, file name)
    defines: tuple[tuple[str, object], ...] = ()  # sorted (name, value)
    varyings: tuple[str, ...] = ()                # outputs captured by transform feedback
    name: str = field(default="", compare=False)
    about: str = field(default="", compare=False)
    kind: str = field(default="", compare=False)


def program_spec(stages: dict[str, str], defines: dict[str, object] | None = None,
                 varyings: tuple[str, ...] = (), **labels: str) -> ProgramSpec:
    """A spec from a stage -> file mapping and a defines dict (sorted, so order never matters)."""
    return ProgramSpec(tuple(stages.items()), tuple(sorted((defines or {}).items())),
                       tuple(varyings), **labels)


def es_sources(spec: ProgramSpec, shader_dir: Path | None = None) -> dict[str, str]:
    """The program of `spec` as GLSL ES 3.00 for WebGL2, stage keyword -> text: the same
    files, includes and defines the cache compiles (shader_source.es_text). Raises
    ShaderCompileError for a stage WebGL2 lacks (a geometry shader) or an unreadable file."""
    folder = Path(shader_dir) if shader_dir else default_shader_dir()
    stages = dict(spec.stages)
    extra = sorted(set(stages) - {"vertex_shader", "fragment_shader"})
    if extra or len(stages) != 2:
        raise ShaderCompileError(f"{spec.name or stages}: WebGL2 runs a vertex and a fragment "
                                 f"shader only (not {', '.join(extra) or 'this set'})")
    return {stage: load_source(folder, file, dict(spec.defines), es=True).text
            for stage, file in stages.items()}


class ProgramCache:
    """Compiles programs on first use and keeps them; counts compilations.

    `generation` goes up on every successful reload, so holders of vertex
    arrays built for the old programs know to rebuild them.
    """

    @classmethod
    def shared(cls, ctx: moderngl.Context, shader_dir: Path | None = None) -> "ProgramCache":
        """The context's cache for `shader_dir`, held once more (give it back: `let_go`)."""
        folder = Path(shader_dir) if shader_dir else default_shader_dir()
        caches = _SHARED.setdefault(ctx, {})
        key = folder.resolve()
        if key not in caches:
            caches[key] = cls(ctx, folder)
        cache = caches[key]
        cache.holders += 1
        return cache

    def let_go(self) -> None:
        """One holder less; the last releases the programs and the context forgets the cache."""
        self.holders -= 1
        if self.holders > 0:
            return
        self.release()
        caches = _SHARED.get(self.ctx, {})
        key = self.shader_dir.resolve()
        if caches.get(key) is self:
            del caches[key]

    def __init__(self, ctx: moderngl.Context, shader_dir: Path | None = None) -> None:
        self.ctx = ctx
        self.shader_dir = Path(shader_dir) if shader_dir else default_shader_dir()
        self.programs: dict[ProgramSpec, moderngl.Program] = {}
        self.sources: dict[ProgramSpec, dict[str, ShaderSource]] = {}
        self.compile_count = 0
        self.compiles_by_kind: dict[str, int] = {}  # of compile_count, by ProgramSpec.kind
        self.compile_seconds = 0.0  # ctx.program() wall time (a driver may defer work to first draw)
        self.generation = 0
        self.holders = 0  # renderers holding a shared cache (`shared`, `let_go`)

    def compiled(self, *kinds: str) -> int:
        """How many programs of these kinds (shading modes, "depth", ...) were compiled."""
        return sum(self.compiles_by_kind.get(k, 0) for k in kinds)

    def has(self, spec: ProgramSpec) -> bool:
        """Whether `spec` is compiled (`get` returns it at once)."""
        return spec in self.programs

    def get(self, spec: ProgramSpec) -> moderngl.Program:
        """The program of `spec`, compiling it the first time."""
        if spec not in self.programs:
            self.programs[spec], self.sources[spec] = self._compile(spec)
        return self.programs[spec]

    def _compile(self, spec: ProgramSpec) -> tuple[moderngl.Program, dict[str, ShaderSource]]:
        sources = {stage: load_source(self.shader_dir, file, dict(spec.defines))
                   for stage, file in spec.stages}
        start = time.perf_counter()
        try:
            program = self.ctx.program(**{stage: s.text for stage, s in sources.items()},
                                       varyings=spec.varyings)
        except moderngl.Error as exc:
            raise ShaderCompileError(describe_error(str(exc), sources)) from None
        self.compile_seconds += time.perf_counter() - start
        self.compile_count += 1
        self.compiles_by_kind[spec.kind] = self.compiles_by_kind.get(spec.kind, 0) + 1
        return program, sources

    def reload(self) -> None:
        """Recompile every cached program from disk, all or none.

        On errors the old programs stay and one ShaderCompileError names each
        distinct error (a broken shared file breaks several programs alike).
        """
        fresh: dict[ProgramSpec, tuple[moderngl.Program, dict[str, ShaderSource]]] = {}
        errors: list[str] = []
        for spec in self.programs:
            try:
                fresh[spec] = self._compile(spec)
            except ShaderCompileError as exc:
                if str(exc) not in errors:
                    errors.append(str(exc))
        if errors:
            for program, _ in fresh.values():  # half a set is useless: release what compiled
                program.release()
            raise ShaderCompileError("; ".join(errors))
        self.release()
        for spec, (program, sources) in fresh.items():
            self.programs[spec], self.sources[spec] = program, sources
        self.generation += 1

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs.clear()
        self.sources.clear()

    def dump(self, directory: Path, overwrite: bool = False) -> list[Path]:
        """Write `dump_files` into `directory`, all or none (app.outputs.claim_outputs):
        existing files are refused unless `overwrite`, before anything is written."""
        files = self.dump_files(directory)
        with claim_outputs(files, overwrite=overwrite, folders=[directory]) as group:
            for path, text in files.items():
                group.write_bytes(path, text.encode("utf-8"))
        return list(files)

    def dump_files(self, directory: Path) -> dict[Path, str]:
        """The final GLSL of every compiled program, each headed by its spec's `about`:
        one file per stage (`phong-1d-0p-0s-spec-2-sided-float32.frag`) and an
        `index.json` mapping each program's key to its files, by path in `directory`."""
        directory = Path(directory)
        files: dict[Path, str] = {}
        index = []
        for spec, sources in self.sources.items():
            about = spec.about or repr((spec.stages, spec.defines))
            header = f"// shadelab program key: {about}\n"
            names = {}
            for stage, src in sources.items():
                path = directory / f"{_stem(spec)}.{_STAGE_SUFFIX[stage]}"
                files[path] = header + src.text + "\n"  # a comment may precede #version
                names[_STAGE_SUFFIX[stage]] = path.name
            index.append({"key": about, "mode": spec.kind, "defines": dict(spec.defines),
                          "files": names})
        files[directory / "index.json"] = json.dumps(index, indent=2) + "\n"
        return files


# Each context's shared caches by resolved shader folder; an entry goes with its context.
_SHARED: "weakref.WeakKeyDictionary[moderngl.Context, dict[Path, ProgramCache]]" = \
    weakref.WeakKeyDictionary()


def _stem(spec: ProgramSpec) -> str:
    if spec.name:
        return spec.name
    first = Path(spec.stages[0][1]).stem
    return "-".join([first, *(f"{n}{v}" for n, v in spec.defines)])


def describe_error(message: str, sources: dict[str, ShaderSource]) -> str:
    """First error line of the driver's log, with file:line instead of string:line.

    The stage comes from the log's wording; link errors name none, so each
    stage's file mapping is tried in turn.
    """
    lines = [ln.strip() for ln in message.splitlines() if ln.strip()]
    stage = next((s for s, label in _STAGE_LABEL.items() if any(label in ln.lower() for ln in lines)),
                 None)
    detail = next((ln for ln in lines if "error" in ln.lower() and ln[:1].isdigit()),
                  lines[-1] if lines else "unknown error")
    if stage in sources:
        return sources[stage].locate(detail)
    for src in sources.values():
        located = src.locate(detail)
        if located != detail:
            return located
    return detail
