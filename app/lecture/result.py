"""What a figure function returns: its panels, caption and measured numbers."""

from dataclasses import dataclass, field

import numpy as np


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

    def add(self, label: str, text: str, key: str, value: object) -> None:
        """Record one measurement both for the page and for numbers.json."""
        self.numbers.append((label, text))
        self.values[key] = value
