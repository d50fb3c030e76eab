"""The faces flat shading lights (app/geometry/faces.py): a quad's two triangles as one."""

import numpy as np

from app.geometry.faces import adjacency, lit_faces, partners
from app.geometry.shapes import make_shape
from tests.support import numerics as ns


def test_quads_pair_and_true_triangles_stay_alone():
    counts = {"cube": 12, "plane": 2 * 4 * 4, "icosphere": 0}
    for shape, paired in counts.items():
        m = make_shape(shape, {"subdivisions": 4} if shape == "plane" else {})
        mate = partners(m.positions, m.faces)
        assert (mate >= 0).sum() == paired, shape
        has = mate >= 0
        assert (mate[mate[has]] == np.flatnonzero(has)).all()  # mutual


def test_a_coarse_torus_s_outer_quads_pair_across_their_shorter_diagonal():
    """Issue 24: on a coarse torus the outer quads' diagonal is no triangle's longest edge
    (the ring's edge is longer); each half's only coplanar neighbour is its other half."""
    m = make_shape("torus", {"segments": 8, "rings": 16})
    mate = partners(m.positions, m.faces)
    assert (mate >= 0).all() and (mate[mate] == np.arange(len(mate))).all()
    at, normal = lit_faces(m.positions, m.faces)
    np.testing.assert_allclose(at, at[mate])
    np.testing.assert_allclose(normal, normal[mate], atol=1e-12)
    cylinder = make_shape("cylinder")  # its caps are fans: no triangle there has one partner
    caps = np.abs(np.cross(*(cylinder.positions[cylinder.faces[:, k]] - cylinder.positions[
        cylinder.faces[:, 0]] for k in (1, 2)))[:, 1]) > 0
    assert caps.sum() == 128 and (partners(cylinder.positions, cylinder.faces)[caps] == -1).all()


def test_the_rule_is_the_suite_s_own_reading_of_it():
    """Two writings of the rule agree: the package's, vectorised, and the suite's, edge by
    edge (tests/support/numerics.py quad_partners), on built-ins and a scan."""
    shapes = [make_shape(s) for s in ("cube", "sphere", "torus", "cylinder", "cone", "icosphere")]
    shapes.append(make_shape("torus", {"segments": 8, "rings": 16}))  # the second rule's pairs
    for m in shapes:
        assert np.array_equal(partners(m.positions, m.faces), ns.quad_partners(m.positions, m.faces))


def test_a_quad_is_lit_at_its_centre_with_its_normal():
    m = make_shape("cube")
    at, normal = lit_faces(m.positions, m.faces)
    mate = partners(m.positions, m.faces)
    np.testing.assert_allclose(at, at[mate])  # both halves: one point, one normal
    np.testing.assert_allclose(normal, normal[mate])
    assert np.allclose(np.abs(at).max(axis=1), 1.0)  # the centre of a side of the 2-unit cube
    np.testing.assert_allclose(np.sort(np.abs(at), axis=1), [[0, 0, 1]] * 12, atol=1e-12)


def test_the_adjacency_puts_the_partner_across_the_shared_edge_only():
    m = make_shape("cube")
    rows = adjacency(m.positions, m.faces)
    corners = rows[:, 0::2]
    assert np.array_equal(corners, m.faces)
    across = rows[:, 1::2]
    elsewhere = (across != corners).sum(axis=1)
    assert (elsewhere == 1).all()  # one edge each has a partner behind it
