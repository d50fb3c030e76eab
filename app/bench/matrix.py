"""The benchmark matrix: presets, the benchmark's scene, and the cells of a run.

A cell is one (mode, tessellation, shininess, image size). The scene is one
UV sphere (segments = 2 x rings, so faces = 4 r (r - 1)) lit by a point light
and a spot light whose cone edge crosses the sphere, so the matrix sees both a
specular highlight and the spot's ramp.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from app.scene.contract import MODES, Scene
from app.scene.parse import parse_scene

Size = tuple[int, int]


@dataclass(frozen=True)
class Plan:
    """What one run measures.

    `time_each_shininess` False times each (mode, faces, size) once and gives
    that timing to every shininess: the exponent changes no work (one pow()
    per evaluation whatever n is), and it divides the run's frames by three.
    """

    name: str
    rings: tuple[int, ...]
    shininess: tuple[float, ...]
    sizes: tuple[Size, ...]
    modes: tuple[str, ...] = MODES
    frames: int = 30
    warmup: int = 3
    time_each_shininess: bool = False
    rounds: int = 3  # visits to each mesh its frames are spread over (see timing.time_interleaved)


PRESETS: dict[str, Plan] = {
    # CI's smoke run: small images, three tessellations, still 30 timed frames.
    "quick": Plan("quick", rings=(5, 20, 80), shininess=(8.0, 64.0, 512.0),
                  sizes=((160, 160), (320, 180))),
    # ~80 to ~500k faces in steps of about 4x (250k too: faces near 512x512's pixel
    # count); 3:54 measured on a shared 2-core llvmpipe machine, within the 5-minute budget.
    "default": Plan("default", rings=(5, 10, 20, 40, 80, 160, 250, 354),
                    shininess=(8.0, 64.0, 512.0), sizes=((512, 512), (1920, 1080))),
    # Twice the tessellations (steps of 2x, up to 1M faces), five exponents, a
    # third size, and every cell timed on its own.
    "full": Plan("full", rings=(5, 7, 10, 14, 20, 28, 40, 57, 80, 113, 160, 226, 354, 500),
                 shininess=(8.0, 32.0, 64.0, 128.0, 512.0),
                 sizes=((512, 512), (1280, 720), (1920, 1080)), time_each_shininess=True),
}


def sphere_faces(rings: int) -> int:
    """Triangles of the UV sphere with `rings` rings and 2 x rings segments."""
    return 4 * rings * (rings - 1)


def rings_for_faces(faces: int) -> int:
    """The ring count whose sphere has the face count nearest `faces` (at least 2)."""
    guess = round(0.5 + 0.5 * (1.0 + max(faces, 0)) ** 0.5)  # 4r(r - 1) = faces
    return min((max(r, 2) for r in (guess - 1, guess, guess + 1)),
               key=lambda r: abs(sphere_faces(r) - faces))


def with_overrides(plan: Plan, **changes: object) -> Plan:
    """`plan` with the options given on the command line (None means keep)."""
    return replace(plan, **{k: v for k, v in changes.items() if v is not None})


@dataclass(frozen=True)
class Cell:
    """One measurement of the matrix."""

    mode: str
    rings: int
    shininess: float
    size: Size

    @property
    def faces(self) -> int:
        return sphere_faces(self.rings)

    @property
    def pixels(self) -> int:
        return self.size[0] * self.size[1]

    def label(self) -> str:
        return f"{self.mode} {self.faces} faces n={self.shininess:g} {self.size[0]}x{self.size[1]}"


def cells(plan: Plan) -> list[Cell]:
    """Every cell of `plan`, in run order: size, then faces, then shininess, then mode.

    The mesh is built once per (size, faces), and the reference once per
    (size, shininess) while that size runs; the size's frames are timed before
    its first cell is measured.
    """
    return [Cell(mode, rings, shininess, size)
            for size in plan.sizes for rings in plan.rings
            for shininess in plan.shininess for mode in plan.modes]


def bench_scene(rings: int, shininess: float) -> Scene:
    """The benchmark's scene through the scene contract: a sphere, a point and a spot light."""
    return parse_scene({
        "camera": {"eye": [0.0, 0.9, 3.4], "target": [0.0, 0.0, 0.0], "fov_y": 40.0,
                   "near": 1.0, "far": 10.0},
        # single-sampled, as every measurement (the contract's default multisamples pictures)
        "render": {"background": [0.08, 0.08, 0.11], "two_sided": True, "samples": 0},
        "light": [
            {"type": "point", "position": [3.0, 2.5, 4.0], "ambient": [0.04, 0.04, 0.05],
             "diffuse": [0.3, 0.33, 0.4], "specular": [0.9, 0.9, 1.0],
             "attenuation": [1.0, 0.02, 0.0]},
            # aimed at (-0.3, 0.3, 0.6) with a narrow cone: its ramp crosses the sphere
            {"type": "spot", "position": [-2.5, 3.5, 3.0], "direction": [2.2, -3.2, -2.4],
             "cutoff": 11.0, "beam_width": 7.0, "ambient": [0.03, 0.03, 0.03],
             "diffuse": [0.9, 0.7, 0.45], "specular": [1.0, 0.9, 0.7],
             "attenuation": [1.0, 0.0, 0.01]},
        ],
        "object": [{
            "mesh": "sphere", "segments": 2 * rings, "rings": rings, "rotate": [25.0, 30.0, 0.0],
            "material": {"ambient": [0.9, 0.35, 0.3], "diffuse": [0.8, 0.25, 0.2],
                         "specular": [0.9, 0.9, 0.9], "shininess": shininess},
        }],
    }, source="<bench scene>")
