"""Levels of detail of a scene object, coarsest first; each is built only when asked for.

Built-in shapes climb by tessellation (their top rung is "full detail", the
scene's own tessellation aside); mesh files by quadric decimation to a ladder
of face ratios (app/adaptive/decimate.py), the file itself at ratio 1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

from app.adaptive.decimate import decimated
from app.geometry.mesh_io import load_mesh_file
from app.geometry.shapes import make_shape
from app.scene.contract import SceneObject

RATIOS = (0.04, 0.1, 0.25, 0.5, 1.0)
MIN_FACES = 64  # a decimation below this is no level worth drawing

# Tessellation parameters, coarsest first; shapes not named here have one level.
SHAPE_LADDERS: dict[str, list[dict[str, int]]] = {
    "sphere": [{"segments": 2 * r, "rings": r} for r in (4, 8, 16, 32, 64, 128)],
    "icosphere": [{"subdivisions": n} for n in range(6)],
    "torus": [{"segments": 2 * r, "rings": r} for r in (6, 12, 24, 48, 96)],
    "cylinder": [{"segments": s} for s in (8, 16, 32, 64, 128)],
    "cone": [{"segments": s} for s in (8, 16, 32, 64, 128)],
    "plane": [{"subdivisions": n} for n in (1, 4, 16, 64)],
}


@dataclass
class Level:
    """One level of detail: its label, (expected) face count, and the object drawing it."""

    index: int
    label: str
    faces: int
    _make: Callable[[], SceneObject] = field(repr=False)
    _object: SceneObject | None = field(default=None, repr=False)

    @property
    def built(self) -> bool:
        return self._object is not None

    def object(self) -> SceneObject:
        """The scene object at this level (decimating a mesh file the first time)."""
        if self._object is None:
            self._object = self._make()
        return self._object


def ladder(obj: SceneObject) -> list[Level]:
    """The levels of detail of `obj`, coarsest first; the last is full detail."""
    path = obj.mesh_path()
    if path is None:
        return _shape_ladder(obj)
    faces = len(load_mesh_file(path).faces)
    ratios = [r for r in RATIOS if r == 1.0 or r * faces >= MIN_FACES]
    levels = []
    for i, ratio in enumerate(ratios):
        make = (lambda: obj) if ratio == 1.0 else (lambda r=ratio: _decimated_object(obj, r))
        levels.append(Level(i, f"ratio {ratio:g}", max(1, round(ratio * faces)), make))
    return levels


def _shape_ladder(obj: SceneObject) -> list[Level]:
    rungs = SHAPE_LADDERS.get(obj.mesh)
    if rungs is None:
        return [Level(0, "as given", len(make_shape(obj.mesh, obj.params).faces), lambda: obj)]
    levels = []
    for i, params in enumerate(rungs):
        rung = replace(obj, params={**obj.params, **params})
        label = " ".join(f"{k} {v}" for k, v in params.items())
        # shape arrays are cheap to make; their GPU upload is what waits for first use
        levels.append(Level(i, label, len(make_shape(rung.mesh, rung.params).faces),
                            lambda r=rung: r))
    return levels


def _decimated_object(obj: SceneObject, ratio: float) -> SceneObject:
    # normals "computed": the decimated file has none, and the object's weighting and
    # crease angle are what the file's normals would be recomputed with
    path = decimated(obj.mesh_path(), ratio)
    return replace(obj, mesh=str(path), normals="computed", base_dir=path.parent)
