"""What a decision is: each object's choice, the budget it answers, what it saves.

Plain data, written to the sidecar and to the decision cache (`as_dict` and
`from_dict` are each other's inverse), so a cached decision is the same object a
fresh one is.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields


@dataclass
class Choice:
    """What one object is drawn with, and what that is predicted to give and save."""

    object: int
    mesh: str
    mode: str
    level: int
    lod: str
    faces: int
    predicted_error: float   # mean ꟻLIP over the object, measured by its probe at this view
    predicted_local: float   # its worst tile above Phong at full detail's
    predicted_ms: float      # the object drawn alone, by the cost model
    phong_full_ms: float     # the object drawn alone in Phong at full detail, by the cost model
    within_budget: bool
    probes: int              # probe renders this object's decision measured

    @property
    def saving(self) -> float:
        """How many times cheaper than Phong at full detail (predicted)."""
        return self.phong_full_ms / self.predicted_ms if self.predicted_ms > 0 else 1.0


@dataclass
class Decision:
    """Every object's choice, the budget it answers and what deciding cost."""

    choices: list[Choice]
    budget: dict
    predicted_frame_ms: float       # the chosen frame, by the cost model
    phong_full_frame_ms: float      # every object in Phong at full detail, by the cost model
    cost_model: str = "default"     # which coefficients predicted the costs
    cost_ms: dict[str, float] = field(default_factory=dict)  # reference, build, probes, total

    @property
    def modes(self) -> tuple[str, ...]:
        return tuple(c.mode for c in self.choices)

    @property
    def saving(self) -> float:
        """How many times cheaper the chosen frame is than always-Phong at full detail
        (predicted)."""
        return self.phong_full_frame_ms / self.predicted_frame_ms if self.predicted_frame_ms > 0 else 1.0

    def as_dict(self) -> dict:
        return {"budget": self.budget, "predicted_frame_ms": self.predicted_frame_ms,
                "phong_full_frame_ms": self.phong_full_frame_ms,
                "predicted_saving": self.saving, "cost_model": self.cost_model,
                "decision_ms": self.cost_ms,
                "objects": [{**asdict(c), "predicted_saving": c.saving} for c in self.choices]}

    @classmethod
    def from_dict(cls, data: dict) -> Decision:
        """The decision `as_dict` wrote (KeyError, TypeError or ValueError if it is not one)."""
        names = [f.name for f in fields(Choice)]
        choices = [Choice(**{n: obj[n] for n in names}) for obj in data["objects"]]
        for c in choices:
            _check_types(c)
        return cls(choices, dict(data["budget"]), float(data["predicted_frame_ms"]),
                   float(data["phong_full_frame_ms"]), str(data["cost_model"]),
                   {str(k): float(v) for k, v in data["decision_ms"].items()})


def _check_types(c: Choice) -> None:
    """A choice read back must have the types a fresh one has."""
    ints = (c.object, c.level, c.faces, c.probes)
    floats = (c.predicted_error, c.predicted_local, c.predicted_ms, c.phong_full_ms)
    if not (all(isinstance(v, int) and not isinstance(v, bool) for v in ints)
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in floats)
            and isinstance(c.within_budget, bool)
            and all(isinstance(v, str) for v in (c.mesh, c.mode, c.lod))):
        raise ValueError("a cached choice with fields of the wrong type")
