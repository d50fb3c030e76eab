"""What a frame costs, predicted from the work it draws: the cost model auto decides by.

A frame costs a constant and a share per pixel, and each object a sum over its
mode's terms in the faces F it draws, the screen area S its faces cover (both
sides, summed: the fragments) and sqrt(F_on_screen x S) (the faces' edges: the
rasteriser's partly covered blocks), each alone and times the number of lights.
S and the share of faces on screen come from the object's full-detail level seen by
the camera (`screen_cover`), the same for every level of it. The coefficients are
fitted per machine by `shadelab bench auto` (app/bench/auto_calibrate.py) to frames'
CPU time and kept in the cache folder; without one, DEFAULT (fitted on the 2-core
llvmpipe machine the docs quote, docs/adaptive.md). Predictions are pure arithmetic, so
the same inputs give the same choice on a loaded machine, unlike timings.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.adaptive.decimate import cache_dir
from app.outputs import write_atomic
from app.render.culling import cull_side, near_plane
from app.render.renderer import Renderer
from app.scene.contract import MODES, Camera

TERMS = ("F", "FL", "S", "SL", "Q", "QL")
FILE = "cost-model.json"
FORMAT = 1


@dataclass(frozen=True)
class Cover:
    """An object's screen footprint at full detail: the area its faces cover (pixels, both
    sides summed) and the share of its faces inside the view."""

    area: float
    on_screen: float


@dataclass(frozen=True)
class ObjectWork:
    """One object drawn in one mode: what its cost is predicted from."""

    mode: str
    faces: int
    lights: int
    cover: Cover

    def terms(self) -> dict[str, float]:
        """The object's features, named `mode:term`."""
        q = math.sqrt(max(self.faces * self.cover.on_screen, 0.0) * self.cover.area)
        base = {"F": float(self.faces), "S": self.cover.area, "Q": q}
        out = {}
        for name, value in base.items():
            out[f"{self.mode}:{name}"] = value
            out[f"{self.mode}:{name}L"] = value * self.lights
        return out


def feature_names() -> list[str]:
    """Every coefficient's name: the frame's own two, then each mode's terms."""
    return ["frame", "pixel"] + [f"{m}:{t}" for m in MODES for t in TERMS]


def frame_features(size: tuple[int, int], works: list[ObjectWork]) -> np.ndarray:
    """The feature vector of a frame of `works` at `size`, in `feature_names()` order."""
    names = feature_names()
    x = np.zeros(len(names))
    x[0], x[1] = 1.0, float(size[0] * size[1])
    index = {n: i for i, n in enumerate(names)}
    for w in works:
        for name, value in w.terms().items():
            x[index[name]] += value
    return x


@dataclass(frozen=True)
class CostModel:
    """Predicted frame milliseconds: coefficients (ms per unit of each feature)."""

    coefficients: dict[str, float]
    source: str = "default"
    fitted: dict = field(default_factory=dict, compare=False)  # how and where, for the record

    def frame_ms(self, size: tuple[int, int], works: list[ObjectWork]) -> float:
        """A frame drawing every one of `works` at `size`."""
        c = np.array([self.coefficients.get(n, 0.0) for n in feature_names()])
        return float(frame_features(size, works) @ c)

    def alone_ms(self, size: tuple[int, int], work: ObjectWork) -> float:
        """A frame drawing `work`'s object alone."""
        return self.frame_ms(size, [work])

    @property
    def id(self) -> str:
        """A digest of the coefficients: a decision made with other ones is another decision."""
        text = json.dumps(sorted(self.coefficients.items()))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# CPU ms per unit of each feature, fitted by app/bench/auto_calibrate.py at fd8051e on the 2-core
# llvmpipe machine (docs/results/auto/default-cost-model.json; docs/adaptive.md, "The cost model").
DEFAULT = CostModel({
    "frame": 1.05, "pixel": 0, "flat:F": 8.99e-05, "flat:FL": 5.88e-06, "flat:S": 9.33e-06,
    "flat:SL": 0, "flat:Q": 8.32e-05, "flat:QL": 0, "gouraud:F": 9.56e-05,
    "gouraud:FL": 2.08e-06, "gouraud:S": 7e-06, "gouraud:SL": 0, "gouraud:Q": 0.000102,
    "gouraud:QL": 0, "phong:F": 6.38e-05, "phong:FL": 0, "phong:S": 7.66e-06,
    "phong:SL": 1.45e-05, "phong:Q": 0.00011, "phong:QL": 6.09e-05,
}, "default")


def screen_cover(renderer: Renderer, camera: Camera | None, size: tuple[int, int]) -> Cover:
    """The footprint of `renderer`'s first object (loaded alone, at full detail) through
    `camera` at `size`: its drawn faces' projected area summed (where the renderer culls the
    faces that face away, app/render/culling.py, only the others) and their share on screen."""
    w, h = size
    frame = renderer.frame(camera, w / h)
    mesh, mvp = renderer.meshes[0], frame.objects[0].mvp
    gpu, of = renderer.gpu_meshes[0], frame.objects[0]
    culled = renderer.options.cull and cull_side(gpu.orientation, of, gpu.bounds,
                                                 near_plane(frame.projection))
    clip = np.c_[mesh.positions, np.ones(len(mesh.positions))] @ mvp.T
    wc = clip[:, 3]
    ahead = (wc[mesh.faces] > 1e-12).all(axis=1)
    xy = clip[:, :2] / np.where(wc > 1e-12, wc, 1.0)[:, None]
    px = (xy + 1.0) * 0.5 * np.array([w, h])
    tri = px[mesh.faces[ahead]]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    inside = (hi[:, 0] >= 0) & (lo[:, 0] < w) & (hi[:, 1] >= 0) & (lo[:, 1] < h)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    signed = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])  # > 0: counter-clockwise on screen
    area = np.abs(signed)
    if culled:  # what GL keeps: its front faces (clockwise under a mirror), or the back ones
        front = (signed > 0) != of.mirrored
        area = np.where(front == (culled == "back"), area, 0.0)
    clipped = np.clip(hi, 0, [w, h]) - np.clip(lo, 0, [w, h])
    share = np.where(inside, np.minimum(1.0, clipped.prod(axis=1) / np.maximum(
        (hi - lo).prod(axis=1), 1e-12)), 0.0)  # a face half out of the view covers half
    faces = max(len(mesh.faces), 1)
    return Cover(float((area * share).sum()), float(inside.sum()) / faces)


def screen_rows(renderer: Renderer, camera: Camera | None, size: tuple[int, int],
                margin: int = 2) -> slice:
    """The image rows (from the top) `renderer`'s first object can reach through `camera`:
    its bounding box, 5 % wider (an analytic surface bulges past its tessellation), `margin`
    rows more; every row where a corner is behind the eye."""
    w, h = size
    p = renderer.meshes[0].positions
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * 1.05 + 1e-9
    corners = centre + half * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    clip = np.c_[corners, np.ones(8)] @ renderer.frame(camera, w / h).objects[0].mvp.T
    if not (clip[:, 3] > 1e-9).all():
        return slice(0, h)
    y = (clip[:, 1] / clip[:, 3] + 1.0) * 0.5 * h  # from the bottom
    top, bottom = h - y.max(), h - y.min()
    return slice(int(np.clip(np.floor(top) - margin, 0, h)), int(np.clip(np.ceil(bottom) + margin, 0, h)))


def model_path() -> Path:
    return cache_dir() / FILE


def load_model(gl_renderer: str) -> CostModel:
    """The calibration kept for `gl_renderer` (the GL_RENDERER string), else DEFAULT; a file
    that does not read as one is ignored (the next calibration replaces it)."""
    try:
        data = json.loads(model_path().read_text())
        if data["format"] != FORMAT or data["gl_renderer"] != gl_renderer:
            return DEFAULT
        coefficients = {str(k): float(v) for k, v in data["coefficients"].items()}
        if not all(math.isfinite(v) and v >= 0.0 for v in coefficients.values()):
            return DEFAULT
        return CostModel(coefficients, f"calibrated {data.get('date', '')}".strip(), data)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return DEFAULT


def store_model(model: CostModel, gl_renderer: str, about: dict) -> Path:
    """Keep `model` as this machine's calibration for `gl_renderer`; returns the file."""
    path = model_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "gl_renderer": gl_renderer, "coefficients": model.coefficients, **about}
    text = json.dumps(doc, indent=1, allow_nan=False) + "\n"
    return write_atomic(path, lambda f: f.write(text.encode()), overwrite=True)
