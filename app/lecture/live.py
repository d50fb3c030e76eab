"""A figure's live view: what a WebGL2 canvas needs to draw the figure's scene as the renderer does.

The payload (JSON, embedded in the page) holds, per variant of the scene (a tessellation,
a crease angle, a light setting), the renderer's own meshes after normals and creases,
each object's model matrix and light x material products, the lights in the renderer's
upload order, and the GLSL ES 3.00 text of the very programs the renderer would draw
that view with (`Renderer.keys`, `es_sources`: the same files, includes and defines).
The browser computes only what the orbit changes: the view matrix, the eye-space lights,
the model-view, its normal matrix (web/live.js, in float64 as app/scene/frame.py does).
"""

from __future__ import annotations

import base64
import copy
import dataclasses
import io
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from PIL import Image

from app.geometry.faces import lit_faces
from app.reference.lighting import shade, to_8bit
from app.reference.raycast import ANALYTIC_SHAPES, raycast
from app.render.programs import es_sources, program_spec
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.render.variants import group_lights
from app.scene.contract import MODES, Scene
from app.scene.frame import LIGHT_CODES, light_products, scene_lights

# A demonstration's Phong stages (shaders/lecture/) that a checkbox swaps in: (label, stages),
# or (label, stages, its own extra defines).
Toggle = tuple


@dataclass
class Variant:
    """One state of a live view's scene; the first of a view's is what the figure shows."""

    label: str
    scene: Scene


@dataclass
class LiveSpec:
    """What a figure's live view offers beyond orbit, modes, light direction and the wipe."""

    variants: list[Variant]
    variant_name: str = ""            # what the variant slider steps through
    toggle: Toggle | None = None      # a wrong-on-purpose Phong program, checked = wrong
    default: int = 0                  # the variant the view opens on: the figure's scene
    shininess: bool = True            # a shininess slider (where some material is specular)


def changed(scene: Scene, label: str, params: dict | None = None, **attributes) -> Variant:
    """A variant: `scene` with every object's `params` updated and `attributes` set."""
    s = copy.copy(scene)
    s.objects = [copy.copy(o) for o in scene.objects]
    for o in s.objects:
        if params:
            o.params = {**o.params, **params}
        for k, v in attributes.items():
            setattr(o, k, v)
    return Variant(label, s)


def png_bytes(image: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 image encoded as PNG."""
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()


def data_uri(png: bytes) -> str:
    """PNG bytes as a `data:image/png;base64,...` URI."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def png_data_uri(image: np.ndarray) -> str:
    """An (H, W, 3) uint8 image as a PNG data URI."""
    return data_uri(png_bytes(image))


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


@dataclass
class ReferenceImage:
    """A float64 reference of one view: its 8-bit image, the pixels it covers, what it is."""

    color: np.ndarray
    covered: np.ndarray
    about: str


def reference_image(r: Renderer, scene: Scene, size: tuple[int, int]) -> ReferenceImage:
    """The float64 reference of `scene`'s default view: the analytic ray cast where every
    object is an analytic shape, else the float64 equation (app/reference/lighting.py) at the
    points and renormalised normals Phong's fragments interpolated."""
    if scene.camera is not None and all(o.mesh in ANALYTIC_SHAPES for o in scene.objects):
        ref = raycast(scene, size)
        return ReferenceImage(ref.color, ref.covered, "the exact surface, ray cast in float64")
    r.load(scene)
    t = r.render(DrawRequest("phong", size, outputs={TARGETS}))
    frame = r.frame(None, size[0] / size[1])
    image = np.array(t.color)
    index = _object_index(r, scene, size)
    for i, obj in enumerate(scene.objects):
        here = t.covered & (index == i)
        image[here] = to_8bit(shade(t.position[here, :3], t.normal[here, :3], frame.lights, obj.material))
    return ReferenceImage(image, t.covered, "the float64 equation at Phong's interpolated points and normals")


def analytic_key(scene: Scene) -> str | None:
    """What the ray cast of `scene` depends on, where it is ray cast (None elsewhere): not the
    tessellation, the normals or their weighting, so a view's tessellation variants share one."""
    if scene.camera is None or not all(o.mesh in ANALYTIC_SHAPES for o in scene.objects):
        return None
    objects = [("sphere" if o.mesh == "icosphere" else o.mesh,
                o.params if o.mesh == "torus" else {}, o.translate, o.rotate, o.scale, o.material)
               for o in scene.objects]
    return repr(_plain((scene.camera, scene_lights(scene), objects, scene.render.background,
                        scene.render.two_sided)))


def _plain(value):
    """`value` with dataclasses as dicts and arrays as lists: a repr that loses no digit
    (numpy's repr rounds to 8)."""
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in sorted(value.items())}
    return value


def _object_index(r: Renderer, scene: Scene, size: tuple[int, int]) -> np.ndarray:
    """Which object covers each pixel (-1 for none): one coverage render per object hidden."""
    if len(scene.objects) == 1:
        return np.zeros((size[1], size[0]), int)
    index = np.full((size[1], size[0]), -1)
    full = r.render(DrawRequest("phong", size, outputs={TARGETS})).position[..., 2]
    for i in range(len(scene.objects)):
        alone = copy.copy(scene)
        alone.objects = [scene.objects[i]]
        r.load(alone)
        depth = r.render(DrawRequest("phong", size, outputs={TARGETS}))
        index[depth.covered & (depth.position[..., 2] == full)] = i
    r.load(scene)
    return index


def _web_scene(scene: Scene) -> Scene:
    """The scene with float32 normals (the page embeds float32 normals), else as given."""
    if scene.render.normal_encoding == "float32":
        return scene
    s = copy.copy(scene)
    s.render = copy.copy(scene.render)
    s.render.normal_encoding = "float32"
    return s


class _Programs:
    """Each distinct program's GLSL ES text, once, by its spec."""

    def __init__(self) -> None:
        self.index: dict = {}
        self.sources: list[dict[str, str]] = []

    def add(self, spec) -> int:
        if spec not in self.index:
            src = es_sources(spec)
            self.index[spec] = len(self.sources)
            self.sources.append({"name": spec.name, "vs": src["vertex_shader"],
                                 "fs": src["fragment_shader"]})
        return self.index[spec]


def _variant(r: Renderer, v: Variant, size: tuple[int, int], toggle: Toggle | None,
             programs: _Programs, reference: Callable) -> dict:
    scene = _web_scene(v.scene)
    r.load(scene)
    frame = r.frame(None, size[0] / size[1])
    keys = {m: r.keys(DrawRequest(m, size)) for m in MODES}
    lights = sorted(scene_lights(scene), key=lambda light: LIGHT_CODES[light.type])
    eye_lights = group_lights(frame.lights)
    objects = []
    for i, (obj, of, mesh) in enumerate(zip(scene.objects, frame.objects, r.meshes, strict=True)):
        base, products = light_products(eye_lights, obj.material)
        progs = {m: programs.add(keys[m][i].spec) for m in MODES}
        if toggle is not None:
            extra = toggle[2] if len(toggle) > 2 else {}
            progs["wrong"] = programs.add(program_spec(toggle[1], {**keys["phong"][i].defines(), **extra},
                                                       name=f"lecture-{keys['phong'][i].slug}"))
        wide = len(mesh.positions) > 65535
        lit_at, lit_normal = lit_faces(mesh.positions, mesh.faces)  # flat's rule, not re-derived
        objects.append({
            "positions": _b64(mesh.positions.astype("<f4")),
            "normals": _b64(mesh.normals.astype("<f4")),
            "face_points": _b64(lit_at.astype("<f4")), "face_normals": _b64(lit_normal.astype("<f4")),
            "indices": _b64(mesh.faces.astype("<u4" if wide else "<u2")), "wide": wide,
            "model": of.model.T.ravel().tolist(), "mirrored": bool(of.mirrored),
            "base": base.tolist(), "shininess": float(obj.material.shininess),
            "products": [{k: getattr(p, k).tolist() for k in ("ambient", "diffuse", "specular")}
                         for p in products],
            "programs": progs})
    ref = reference(r, scene, size)
    camera = r.scene_camera
    return {"label": v.label, "objects": objects, "reference": png_data_uri(ref.color),
            "reference_about": ref.about, "background": [float(c) for c in scene.render.background],
            "two_sided": bool(scene.render.two_sided), "mode": scene.render.mode,
            "camera": {"eye": camera.eye.tolist(), "target": camera.target.tolist(),
                       "up": camera.up.tolist(), "fov_y": camera.fov_y, "near": camera.near,
                       "far": camera.far},
            "eye_scale": frame.eye_scale,
            "lights": [{"type": LIGHT_CODES[light.type], "space": light.space,
                        "position": light.position.tolist(), "direction": light.direction.tolist(),
                        "attenuation": light.attenuation.tolist(),
                        "cutoff": float(np.radians(light.cutoff)),
                        "beam_width": float(np.radians(light.beam_width))} for light in lights],
            "specular": any(k.structure is not None and k.structure.specular for k in keys["phong"])}


def live_payload(r: Renderer, spec: LiveSpec, size: tuple[int, int], figure: str,
                 reference: Callable = reference_image) -> dict:
    """The JSON-able payload of one live view (web/live.js reads it) at canvas `size` = (W, H).
    `reference(renderer, scene, size)` gives each variant's wipe image (a ReferenceImage).
    Raises ShaderCompileError for a program WebGL2 cannot run."""
    programs = _Programs()
    cache: dict[str, ReferenceImage] = {}

    def shared(r: Renderer, scene: Scene, size: tuple[int, int]) -> ReferenceImage:
        key = analytic_key(scene)
        if key is None:
            return reference(r, scene, size)
        if key not in cache:
            cache[key] = reference(r, scene, size)
        return cache[key]

    variants = [_variant(r, v, size, spec.toggle, programs, shared) for v in spec.variants]
    return {"figure": figure, "size": list(size), "variants": variants, "default": spec.default,
            "variant_name": spec.variant_name, "programs": programs.sources,
            "toggle": spec.toggle[0] if spec.toggle else "",
            "shininess": spec.shininess and any(v["specular"] for v in variants)}
