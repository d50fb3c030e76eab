"""What a figure function returns: its panels, caption and measured numbers."""

from dataclasses import dataclass, field

import numpy as np

# A figure's rendered panels are single-sampled where its numbers (and the tests' oracles)
# read those very pixels: a multisampled pixel on an edge mixes two faces, or a face and the
# background, which no per-pixel equation or ray cast gives. Pictures only shown are
# multisampled (Gallery.picture), as `shadelab render` draws them.
SINGLE_SAMPLED = ("single-sampled (one sample per pixel, so edges are aliased): the numbers are "
                  "read from these pixels, and a multisampled edge pixel mixes two faces or the "
                  "background, which the per-pixel reference does not")


def multisampled(samples: int, measured: str = "") -> str:
    """The sampling line of a figure whose pictures are `samples`x multisampled; `measured`
    names its panels that are single-sampled because its numbers read them."""
    single = f"; {measured}: {SINGLE_SAMPLED}" if measured else ""
    return f"{samples}x multisampled (anti-aliased, as shadelab render draws pictures){single}"


@dataclass
class Panel:
    """One image of a figure; `wrong` marks a deliberately wrong demonstration."""

    name: str            # file-name part: NN-slug-NAME.png
    label: str           # shown under the image
    image: np.ndarray    # (H, W, 3) uint8
    wrong: bool = False


@dataclass
class Result:
    """A drawn figure. `numbers` are (label, text) shown on the page; `values` the raw
    measurements, written to numbers.json for scripts and tests; `reference` and
    `measures` say, on the page, what it is compared against and what its numbers measure."""

    panels: list[Panel]
    caption: str
    numbers: list[tuple[str, str]] = field(default_factory=list)
    values: dict[str, object] = field(default_factory=dict)
    reference: str = ""   # what the figure is compared against
    measures: str = ""    # what its numbers measure
    sampling: str = SINGLE_SAMPLED  # how its rendered panels were sampled, and why

    def add(self, label: str, text: str, key: str, value: object) -> None:
        """Record one measurement both for the page and for numbers.json."""
        self.numbers.append((label, text))
        self.values[key] = value
