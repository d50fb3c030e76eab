"""Shader variants: a scene's structure as #defines, and the program spec it compiles to.

The structure is what changes the *code* a program needs, never a value:

- the shading mode (which stages run, where lighting is evaluated);
- how many directional, point and spot lights shine (disabled lights do not,
  and a scene without lights has the headlight: app.scene.frame.scene_lights);
- whether any point or spot light is attenuated, whether specular is used
  (some material ks times light Is non-zero), whether the material emits;
- whether lighting is two-sided, and how vertex normals are stored;
- whether the caller reads the diagnostic targets (eye-space position and
  normal, the face index): only tests and benchmarks do, so an image's
  program writes colour alone and the DIAGNOSTIC variant writes all three.

A specialised program gets all of it as constants (shaders/variant.glsl), so a
colour, a position or a shininess never recompiles, while adding a spot light
compiles one new program, once. The uber program's key is only the mode and
the normal storage: it reads the rest from uniforms (`uber_uniforms`).
A key's `spec` (its mode's stage files plus its defines) is what the program
cache (app/render/programs.py) is keyed by.
"""

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from app.geometry.normal_encoding import encoding
from app.render.programs import ProgramSpec, program_spec
from app.scene.contract import MAX_LIGHTS, Material
from app.scene.frame import FAST_NORMALIZE_RANGE, LIGHT_CODES, EyeLight

# The stages of each shading mode: where the lighting equation runs differs.
STAGES: dict[str, dict[str, str]] = {
    "flat": {"vertex_shader": "flat.vert", "fragment_shader": "flat.frag"},
    "flat-geometry": {"vertex_shader": "flat.vert", "geometry_shader": "flat.geom",
                      "fragment_shader": "flat.frag"},
    "gouraud": {"vertex_shader": "gouraud.vert", "fragment_shader": "gouraud.frag"},
    "phong": {"vertex_shader": "phong.vert", "fragment_shader": "phong.frag"},
}
# Modes whose programs read the vertex normal (flat derives the face normal).
_READS_NORMALS = ("gouraud", "phong")
# Vectors the CPU can prove, per frame, to be 0 or of a length in FAST_NORMALIZE_RANGE, so
# the shader may normalise them branch-free (lighting.glsl fast_normalize): the view
# vector V = -P of a Phong fragment, and the normal N of a Gouraud vertex, a flat face
# (its vertex path) or a Phong fragment. Everything else keeps safe_normalize.
FAST = {"view": "FAST_VIEW", "normal": "FAST_NORMAL"}
# The normal matrix maps unit normals to lengths >= its smallest singular value; margins
# against float32 rounding (~1e-6 of |N| <= 3) and the normal encodings (~5e-3): far inside.
FAST_NORMAL_FLOOR = 1e-3
FAST_INTERPOLATION_FLOOR = 0.02


@dataclass(frozen=True)
class Structure:
    """The lighting structure one object is drawn with."""

    dir_lights: int = 0
    point_lights: int = 0
    spot_lights: int = 0
    attenuation: bool = False
    specular: bool = False
    two_sided: bool = False

    @property
    def num_lights(self) -> int:
        return self.dir_lights + self.point_lights + self.spot_lights


@dataclass(frozen=True)
class ProgramKey:
    """Everything a shading program's code depends on; equal keys give equal specs."""

    mode: str
    uber: bool = False
    structure: Structure | None = None  # None for uber programs: it comes in uniforms
    normal_encoding: str | None = None  # None where the program reads no normals
    diagnostic: bool = False            # also writes the position and normal targets
    flat_path: str | None = None        # flat mode only: one of FLAT_PATHS
    fast: frozenset[str] = frozenset()  # of FAST: vectors normalised branch-free

    def defines(self) -> dict[str, object]:
        """The #defines written after #version (shader_source.format_defines)."""
        defines: dict[str, object] = {"DIAGNOSTIC": True} if self.diagnostic else {}
        defines.update({FAST[name]: True for name in sorted(self.fast)})
        if self.flat_path == "geometry":
            defines["FLAT_GEOMETRY"] = True
        if self.normal_encoding is not None:
            defines["NORMAL_ENCODING"] = encoding(self.normal_encoding).code
        if self.uber:
            defines.update(UBER=True, MAX_LIGHTS=MAX_LIGHTS)
            return defines
        s = self.structure
        defines.update(NUM_DIR_LIGHTS=s.dir_lights, NUM_POINT_LIGHTS=s.point_lights,
                       NUM_SPOT_LIGHTS=s.spot_lights, USE_ATTENUATION=int(s.attenuation),
                       USE_SPECULAR=int(s.specular), TWO_SIDED=int(s.two_sided))
        return defines

    @property
    def layout(self) -> str:
        """The mesh buffers this program draws from (app/render/gpu_mesh.py LAYOUTS): flat's
        vertex path reads the flat layout, every other program the shared buffers."""
        if self.mode != "flat":
            return "shared"
        return "flat" if self.flat_path == "vertex" else "adjacency"

    @property
    def spec(self) -> ProgramSpec:
        """The program cache's key: this mode's stage files and this key's defines."""
        stages = STAGES["flat-geometry" if self.flat_path == "geometry" else self.mode]
        return program_spec(stages, self.defines(), name=self.slug, about=repr(self),
                            kind=self.mode)

    @property
    def label(self) -> str:
        """Short text for a HUD or a log: `phong 1d 2p 0s att spec 2-sided f32`."""
        parts = [self.mode]
        if self.flat_path == "geometry":
            parts.append("geometry")
        if self.uber:
            parts.append("uber")
        else:
            s = self.structure
            parts += [f"{s.dir_lights}d", f"{s.point_lights}p", f"{s.spot_lights}s"]
            flags = {"att": s.attenuation, "spec": s.specular, "2-sided": s.two_sided}
            parts += [name for name, on in flags.items() if on]
        if self.normal_encoding is not None:
            parts.append(self.normal_encoding)
        if self.diagnostic:
            parts.append("diagnostic")
        return " ".join(parts)

    @property
    def slug(self) -> str:
        """The label as a file-name stem, `phong-1d-2p-0s-att-spec-2-sided-float32`, and the
        fast normalisations (not in the label: they follow the frame, not the scene's
        structure, and the viewer's HUD names programs by scene_keys, which has no frame)."""
        return "-".join([self.label.replace(" ", "-")] + [f"fast-{n}" for n in sorted(self.fast)])


def group_lights(lights: Iterable[EyeLight]) -> list[EyeLight]:
    """Lights in upload order: directional, then point, then spot (stable within a type)."""
    return sorted(lights, key=lambda light: LIGHT_CODES[light.type])


def is_attenuated(light: EyeLight) -> bool:
    """Whether f_att = 1 / max(c1 + c2 d + c3 d^2, 1) can differ from 1 (all c are >= 0)."""
    if light.type == "directional":
        return False
    c1, c2, c3 = (float(c) for c in light.attenuation)
    return c2 != 0.0 or c3 != 0.0 or c1 > 1.0


def uses_specular(lights: Iterable[EyeLight], material: Material) -> bool:
    """Whether some light's Is times the material's ks is non-zero in some channel."""
    ks = np.asarray(material.specular, dtype=np.float64)
    return any(bool(np.any(np.asarray(light.specular) * ks != 0.0)) for light in lights)


def structure(lights: list[EyeLight], material: Material, two_sided: bool) -> Structure:
    """The structure of drawing one object with `material` under the shining `lights`."""
    counts = {kind: sum(light.type == kind for light in lights) for kind in LIGHT_CODES}
    return Structure(
        dir_lights=counts["directional"], point_lights=counts["point"], spot_lights=counts["spot"],
        attenuation=any(is_attenuated(light) for light in lights),
        specular=uses_specular(lights, material),
        two_sided=bool(two_sided),
    )


def program_key(mode: str, s: Structure, shaders: str = "specialised",
                normal_encoding: str = "float32", diagnostic: bool = False,
                flat_path: str = "vertex", fast: frozenset[str] = frozenset()) -> ProgramKey:
    """The cache key of the program drawing structure `s` in `mode` with these shaders
    (`diagnostic`: writing the position and normal targets too; `flat_path`: FLAT_PATHS,
    app/render/request.py, where RenderOptions checks both; `fast`: what
    `fast_normalizations` proved)."""
    encoding = normal_encoding if mode in _READS_NORMALS else None
    common = dict(normal_encoding=encoding, diagnostic=diagnostic,
                  flat_path=flat_path if mode == "flat" else None, fast=frozenset(fast))
    if shaders == "uber":
        return ProgramKey(mode, uber=True, **common)
    return ProgramKey(mode, structure=s, **common)


def fast_normalizations(mode: str, flat_path: str, view_range: tuple[float, float],
                        normal_floor: float, interpolation_floor: float,
                        multisampled: bool = False) -> frozenset[str]:
    """Which of FAST one object's program may use this frame, proved in float64 on the CPU.

    V = -P only in Phong, where P is a fragment's, inside the frustum: |P| lies in
    `view_range` (Frame.view_range, halved and doubled against clipping's rounding);
    vertices and face centroids may lie anywhere, the eye included. Not when
    `multisampled`: a partly covered pixel interpolates its fragment's inputs at the
    pixel centre, which may lie outside the triangle, so P and N are extrapolated
    (by any amount near a plane's vanishing line) and neither is proved. N = the normal
    matrix times a unit normal (or 0, a degenerate face's) has |N| >= `normal_floor`
    (ObjectFrame.normal_floor); a Phong fragment's is an interpolation of its face's,
    longer than `interpolation_floor` (app.geometry.normals.interpolation_floor) times
    that. H = L + V and L are never proved: L = -V or a light on the surface makes
    them any length, 0 excluded (e.g. 1e-37 where L and V differ by an ulp).
    """
    low, high = FAST_NORMALIZE_RANGE
    fast = set()
    if mode == "phong" and multisampled:
        return frozenset()
    if mode == "phong" and view_range[0] / 2 >= low and view_range[1] * 2 <= high:
        fast.add("view")
    lifts = {"gouraud": 1.0, "phong": interpolation_floor,
             "flat": 1.0 if flat_path == "vertex" else 0.0}.get(mode, 0.0)
    if normal_floor >= FAST_NORMAL_FLOOR and lifts >= FAST_INTERPOLATION_FLOOR:
        fast.add("normal")
    return frozenset(fast)


def uber_uniforms(s: Structure) -> dict[str, object]:
    """The uniforms that stand in for the structure's defines in the uber program."""
    return {"u_num_lights": s.num_lights, "u_use_attenuation": s.attenuation,
            "u_use_specular": s.specular, "u_two_sided": s.two_sided}


def object_keys(scene, lights: list[EyeLight], mode: str, shaders: str = "specialised",
                diagnostic: bool = False, flat_path: str = "vertex",
                fast: list[frozenset[str]] | None = None) -> list[tuple[Structure, ProgramKey]]:
    """Each of `scene`'s objects' structure and program key in `mode`, in object order.

    `lights` are the frame's shining lights (app.scene.frame.prepare_frame); `fast`, one
    per object, what fast_normalizations proved (none where not given). The
    renderer draws with these; a HUD uses them to name other modes' programs.
    """
    render = scene.render
    fast = fast or [frozenset()] * len(scene.objects)
    out = []
    for obj, f in zip(scene.objects, fast, strict=True):
        s = structure(lights, obj.material, render.two_sided)
        out.append((s, program_key(mode, s, shaders, render.normal_encoding, diagnostic,
                                   flat_path, f)))
    return out


def scene_keys(scene, lights: list[EyeLight], mode: str, shaders: str = "specialised"
               ) -> list[ProgramKey]:
    """The program keys `object_keys` gives, without repeats."""
    keys: list[ProgramKey] = []
    for _, key in object_keys(scene, lights, mode, shaders):
        if key not in keys:
            keys.append(key)
    return keys
