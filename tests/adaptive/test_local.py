"""The local bound rejects what the mean misses: the lecture's lost highlight and flat facets
under a point and a spot light (the cases `bench auto` checks, app/bench/auto_failures.py).

Oracle: each failing candidate's probe keeps the mean ꟻLIP inside the default budget, so
a mean alone would accept it; the default local bound must reject it, and the decision at
the default budgets must not draw it (where it is the cheaper, lifting the bound draws a
failing candidate: the bound is what rejects it)."""

import pytest

from app.adaptive.choose import DEFAULT_BUDGET, DEFAULT_LOCAL_BUDGET, Candidate
from app.adaptive.session import Session
from app.bench.auto_failures import SIZE, cases


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


CASES = dict(cases())


@pytest.mark.parametrize("case, mode, level", [
    ("highlight n=512", "gouraud", 3),      # the highlight smeared across faces: lost
    ("highlight n=512", "gouraud", 4),      # a blocky highlight
    ("facets, spot light", "flat", 2),      # the bundled scene's floor under its spot
])
def test_the_default_local_bound_rejects_what_the_mean_accepts(gl_ctx, case, mode, level):
    session = Session(gl_ctx, CASES[case], SIZE)
    try:
        failing = Candidate(mode, level, session.ladders[0][level].faces)
        errors = session.errors(0, failing)
        assert errors["flip"] <= DEFAULT_BUDGET  # the mean would take it
        assert errors["local"] > DEFAULT_LOCAL_BUDGET
        chosen = session.decide().choices[0]
        assert chosen.within_budget and chosen.predicted_local <= DEFAULT_LOCAL_BUDGET
        assert (chosen.mode, chosen.level) != (mode, level)
        if session.predicted_ms(0, failing) < chosen.predicted_ms:  # only the bound stops it
            lifted = session.decide(local_budget=1.0).choices[0]
            assert lifted.predicted_local > DEFAULT_LOCAL_BUDGET  # without it, a failing one is drawn
            assert lifted.predicted_ms < chosen.predicted_ms
    finally:
        session.release()


def test_the_floors_facets_under_a_close_point_light_are_rejected(gl_ctx):
    """Flat lights each of the floor's quads once (app/geometry/faces.py), so at 256 quads
    the facets are plain enough for the mean to refuse them, and the local bound with it."""
    session = Session(gl_ctx, CASES["facets, point light"], SIZE)
    try:
        failing = Candidate("flat", 2, session.ladders[0][2].faces)
        errors = session.errors(0, failing)
        assert errors["flip"] > DEFAULT_BUDGET and errors["local"] > DEFAULT_LOCAL_BUDGET
        chosen = session.decide().choices[0]
        assert (chosen.mode, chosen.level) != ("flat", 2) and chosen.within_budget
    finally:
        session.release()


def test_phong_at_full_detail_is_always_inside_the_local_bound(gl_ctx):
    """The local figure counts what a choice adds above Phong at full detail: Phong at full
    detail itself is 0, so some choice always meets the bound."""
    for scene in CASES.values():
        session = Session(gl_ctx, scene, (96, 72))
        try:
            assert session.errors(0, session.levels.phong_full(0))["local"] == 0.0
        finally:
            session.release()
