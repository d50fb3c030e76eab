"""The lecture's figures, in the slides' order: number, title, scene file and drawing function.

To add a figure: write its scene as assets/scenes/lecture/NN-slug.toml, a function
`draw(g: Gallery, scene: Scene) -> Result` in one of the fig_* modules, and a line
here; then a test in tests/lecture/test_figures.py (docs/lecture.md).
"""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from app.errors import ShadelabError
from app.lecture import fig_equation, fig_flat, fig_smooth, fig_transform
from app.lecture.gallery import Gallery
from app.lecture.live import LiveSpec, Variant
from app.lecture.result import Result
from app.resources import asset_dir
from app.scene.contract import Scene


def same_scene(scene: Scene) -> LiveSpec:
    """The default live view: the figure's scene file as it is."""
    return LiveSpec([Variant("", scene)])


@dataclass(frozen=True)
class Figure:
    number: int
    slug: str
    title: str
    draw: Callable[[Gallery, Scene], Result]
    slide: str = ""  # the slide's title in the lecture (Italian), quoted on the page
    live: Callable[[Scene], LiveSpec] = same_scene  # the live view's variants and switch

    @property
    def stem(self) -> str:
        """`01-four-factors`: the scene file's and the PNGs' name."""
        return f"{self.number:02d}-{self.slug}"

    def scene_path(self) -> Path:
        return scene_dir() / f"{self.stem}.toml"


FIGURES: list[Figure] = [
    Figure(1, "four-factors", "The four factors", fig_equation.four_factors,
           "I 4 fattori che consideriamo"),
    Figure(2, "attenuation", "Attenuation", fig_equation.attenuation, "Equazione di Lighting",
           fig_equation.attenuation_live),
    Figure(3, "spotlight", "The spotlight", fig_equation.spotlight, "Equazione di Lighting",
           fig_equation.spotlight_live),
    Figure(4, "face-normal", "The face normal", fig_flat.face_normal, "Normale di un triangolo"),
    Figure(5, "flat-false-edges", "Flat shading's false edges", fig_flat.false_edges,
           "Flat shading: problema", fig_flat.tessellation_live),
    Figure(6, "more-faces", "More faces, still edges", fig_flat.more_faces,
           "Flat shading: problema", fig_flat.tessellation_live),
    Figure(7, "mach-bands", "Mach bands", fig_flat.mach_bands, "Flat shading: problema"),
    Figure(8, "gouraud", "Gouraud, 1971", fig_smooth.gouraud, "‘Gouraud’ Shading"),
    Figure(9, "vertex-normals", "Vertex normals", fig_smooth.vertex_normals, "Normali per vertice",
           fig_smooth.weighting_live),
    Figure(10, "normal-source", "Where the normal comes from", fig_smooth.normal_source,
           "Scelta Fondamentale", fig_smooth.source_live),
    Figure(11, "renormalisation", "Phong, 1973, and renormalisation", fig_smooth.renormalisation,
           "Si può fare meglio", fig_smooth.renormalisation_live),
    Figure(12, "small-highlight", "Gouraud against Phong on a small highlight",
           fig_smooth.small_highlight, "Gouraud contro Phong shading", fig_flat.tessellation_live),
    Figure(13, "real-edges", "Smooth shading also removes the real edges", fig_smooth.real_edges,
           "sia per il Gouraud che per il Phong shading", fig_smooth.crease_live),
    Figure(14, "no-projection", "Normals get the model-view, not the projection",
           fig_transform.no_projection, "Cosa succede alle normali?", fig_transform.projection_live),
    Figure(15, "normal-matrix", "The normal matrix", fig_transform.normal_matrix,
           "Trasformazione delle normali", fig_transform.normal_matrix_live),
    Figure(16, "where-computed", "Where the lighting is computed", fig_transform.where_computed,
           "Dove avviene la computazione del lighting?"),
]
BY_NUMBER = {f.number: f for f in FIGURES}


def scene_dir() -> Path:
    return asset_dir() / "scenes" / "lecture"


def figure(number: int) -> Figure:
    """Figure `number`, or a one-line error naming the numbers there are."""
    if number not in BY_NUMBER:
        raise ShadelabError(f"no lecture figure {number} (there are 1 to {len(FIGURES)})")
    return BY_NUMBER[number]


def parse_only(text: str) -> list[Figure]:
    """`--only 1,3,5` as figures in the lecture's order; a bad entry is a one-line error."""
    numbers = set()
    for part in text.split(","):
        try:
            numbers.add(int(part.strip()))
        except ValueError:
            raise ShadelabError(f"--only: {part.strip()!r} is not a figure number "
                                f"(expected numbers such as 1,3,5)") from None
    return [figure(n) for n in sorted(numbers)]
