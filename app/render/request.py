"""What a caller asks of the renderer: a frozen DrawRequest, and the Rendered reply.

One request names everything a draw depends on besides the loaded scene: the modes,
the size, the camera (passed per call, as three.js' `render(scene, camera)`: nothing
of the view is renderer state), where in the bound framebuffer, what to read back,
which part of the faces, whether to count fragments, and the multisampling.
`RenderOptions` are the renderer's settings that change which programs it picks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from app.scene.contract import MODES, Camera

# What a render reads back: colour always; "coverage" (which pixels some triangle covers,
# from alpha: one 8-bit readback) or "targets" (also the float eye-space position and
# normal each pixel was shaded with: the diagnostic programs). Both are single-sampled.
COLOR, COVERAGE, TARGETS = "color", "coverage", "targets"
OUTPUTS = (COLOR, COVERAGE, TARGETS)
SHADER_KINDS = ("specialised", "uber")
# Where flat shading evaluates the equation once per face: the vertex shader on each face's
# own vertex of the mesh's flat layout (app/render/gpu_mesh.py), or a geometry shader over
# the shared buffers (no extra memory). The vertex path is faster from 20k faces
# (docs/performance.md), so it is the default.
FLAT_PATHS = ("vertex", "geometry")
PREPASS_CHOICES = ("auto", "always", "never")  # app/render/passes.py

# One shading mode for every object, or one per object in object order (adaptive quality).
Modes = str | Sequence[str]


@dataclass(frozen=True)
class RenderOptions:
    """Which programs a renderer draws with, and the memory it may use.

    `shaders`: SHADER_KINDS, programs generated for each scene structure or one uber program
    per mode (app/render/variants.py); `flat_path`: FLAT_PATHS; `max_memory`: bytes a scene
    and its images may need (app/scene/budget.py), None for half of what is free.
    Raises ValueError for an unknown kind or path (checked here, once).
    """

    shaders: str = "specialised"
    flat_path: str = "vertex"
    max_memory: int | None = None
    cull: bool = True        # cull where proven (app/render/culling.py); False: never
    prepass: str = "auto"    # PREPASS_CHOICES: where measured to pay, always, or never

    def __post_init__(self) -> None:
        if self.shaders not in SHADER_KINDS:
            raise ValueError(f"unknown shaders {self.shaders!r}; expected one of "
                             f"{', '.join(SHADER_KINDS)}")
        if self.flat_path not in FLAT_PATHS:
            raise ValueError(f"unknown flat path {self.flat_path!r}; expected one of "
                             f"{', '.join(FLAT_PATHS)}")
        if self.prepass not in PREPASS_CHOICES:
            raise ValueError(f"unknown pre-pass rule {self.prepass!r}; expected one of "
                             f"{', '.join(PREPASS_CHOICES)}")


@dataclass(frozen=True)
class DrawRequest:
    """One draw of the loaded scene.

    `modes`: one mode, one per object, or None for the scene's. `size`: the viewport
    (draw) or image (render) in pixels, None for the scene's. `camera`: None for the
    loaded scene's (its own, or its framing: Renderer.scene_camera). `origin`: the
    viewport's corner in the bound framebuffer (draw only). `outputs`: of OUTPUTS.
    `part` = (k, n): the k-th of n equal runs of each object's faces, in index order; n
    such draws into one framebuffer, cleared once, give one whole draw's pixels. `count_
    fragments`: an occlusion query per object (DrawStats.fragments). `samples`: a render's
    multisampling, None for the scene's (coverage, targets and a render that counts fragments
    are always single-sampled: measurements; a draw into a multisampled framebuffer counts
    its samples).
    Raises ValueError for a bad part or output (a size the driver cannot take is the
    renderer's to refuse).
    """

    modes: Modes | None = None
    size: tuple[int, int] | None = None
    camera: Camera | None = None
    origin: tuple[int, int] = (0, 0)
    outputs: frozenset[str] = field(default=frozenset({COLOR}))
    part: tuple[int, int] = (0, 1)
    count_fragments: bool = False
    samples: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.modes, str | None):  # a sequence: kept as a tuple (hashable)
            object.__setattr__(self, "modes", tuple(self.modes))
        object.__setattr__(self, "outputs", frozenset(self.outputs) | {COLOR})
        if not self.outputs <= set(OUTPUTS):
            raise ValueError(f"unknown outputs {sorted(self.outputs - set(OUTPUTS))}; "
                             f"expected some of {', '.join(OUTPUTS)}")
        k, n = self.part
        if not 0 <= k < n:
            raise ValueError(f"part must be (k, n) with 0 <= k < n, got {self.part}")
        if TARGETS in self.outputs and self.part != (0, 1):
            # gl_PrimitiveID, the geometry path's face index, restarts in each draw
            raise ValueError("a draw with targets is drawn whole (its face indices count per draw)")

    @property
    def diagnostic(self) -> bool:
        """Whether the draw writes the position and normal targets (attachments 1, 2)."""
        return TARGETS in self.outputs


def object_modes(modes: Modes, count: int) -> list[str]:
    """One mode per object, each checked (ValueError otherwise)."""
    out = [modes] * count if isinstance(modes, str) else list(modes)
    if len(out) != count:
        raise ValueError(f"{len(out)} modes for {count} objects")
    for m in out:
        if m not in MODES:
            raise ValueError(f"unknown shading mode {m!r}; expected one of {', '.join(MODES)}")
    return out


@dataclass
class DrawStats:
    """What the last draw cost, in lighting evaluations and geometry."""

    mode: str = ""
    faces: int = 0
    vertices: int = 0
    fragments: int = 0    # samples shaded: they passed the depth test (occlusion query)
    evaluations: int = 0  # of the lighting equation, per light loop
    per: str = ""         # what one evaluation is for: face, vertex or fragment
    visible: int = 0      # samples the final image shows (counted with the fragments)
    culled: int = 0       # objects drawn with their faces that face away culled
    prepassed: int = 0    # objects drawn with a depth pre-pass

    @property
    def overdraw(self) -> float | None:
        """Fragments shaded per visible sample (None where not counted)."""
        return self.fragments / self.visible if self.visible else None


@dataclass
class Rendered:
    """One offscreen render read back. `position` and `normal` are there with the "targets"
    output: (H, W, 4) float32 eye-space position (w = 1 where covered) and the unit normal
    the equation used (w = the face index in flat mode). Row 0 is the top of the image."""

    color: np.ndarray                     # (H, W, 3) uint8
    stats: DrawStats
    coverage: np.ndarray | None = None    # (H, W) bool, with "coverage"
    position: np.ndarray | None = None
    normal: np.ndarray | None = None

    @property
    def covered(self) -> np.ndarray:
        """Pixels some triangle covers (needs the "coverage" or "targets" output)."""
        if self.position is not None:
            return self.position[..., 3] > 0
        if self.coverage is None:
            raise ValueError("coverage was not asked for (outputs: coverage or targets)")
        return self.coverage
