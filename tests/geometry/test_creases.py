"""The default crease rule (app/geometry/creases.py, issue 24): a scan stays smooth, a CAD
part keeps its edges.

Oracles: meshes whose dihedral angles are known by construction (a cube: 90 degree edges;
a faceted cylinder: 360/n between facets, 90 at its rims; a sphere with radial noise, a
scan's continuous bend), and the public meshes' own character (the scanned bunny, the CAD
parts featuretype.STL and fandisk.obj).
"""

import math

import numpy as np
import pytest

from app.geometry.creases import choose_crease, dihedral_angles, smoothed_features
from app.geometry.mesh_io import load_mesh_file
from app.geometry.normals import NO_SPLIT
from app.geometry.shapes import make_shape
from tests.support.meshes import MESH_DIR


def cylinder(segments: int, rows: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """A closed faceted cylinder: `segments` flat facets (360/segments degrees apart), each
    cut into `rows` quads (0 degrees between them), and two flat caps (90 degrees)."""
    a = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1)
    heights = np.linspace(-1.0, 1.0, rows + 1)
    side = np.array([[x, y, z] for z in heights for x, y in ring])
    points = np.vstack([side, [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]])
    faces = []
    for r in range(rows):
        for s in range(segments):
            i, j = r * segments + s, r * segments + (s + 1) % segments
            faces += [[i, j, j + segments], [i, j + segments, i + segments]]
    bottom, top, last = len(side), len(side) + 1, rows * segments
    for s in range(segments):
        t = (s + 1) % segments
        faces += [[bottom, t, s], [top, last + s, last + t]]
    return points, np.array(faces)


def test_dihedral_angles_of_a_cube_are_its_right_angles_and_its_flat_diagonals():
    cube = make_shape("cube", {})
    angles = np.sort(dihedral_angles(cube.positions, cube.faces))  # welded: one closed cube
    assert len(angles) == 18  # 12 edges and 6 face diagonals
    assert np.allclose(angles[:6], 0.0, atol=1e-6) and np.allclose(angles[6:], 90.0)


def test_a_faceted_cylinder_keeps_its_rims_sharp_and_its_facets_smooth():
    points, faces = cylinder(24)  # facets 15 degrees apart, rims at 90
    choice = choose_crease(dihedral_angles(points, faces))
    assert 15.0 < choice.angle < 90.0
    assert choice.features == 2 * 24  # the two rims, every edge of them


def test_a_noisy_sphere_like_a_scan_stays_smooth():
    sphere = make_shape("sphere", {"segments": 96, "rings": 48})
    rng = np.random.default_rng(3)
    bumpy = sphere.positions * (1 + 0.02 * rng.standard_normal((len(sphere.positions), 1)))
    angles = dihedral_angles(bumpy, sphere.faces)
    assert (angles > 30.0).any()  # the noise has sharp edges a 30-degree crease would cut
    assert choose_crease(angles).angle == NO_SPLIT


def test_the_scanned_bunny_is_smooth_and_the_cad_parts_keep_their_feature_edges():
    def choice(name: str):
        mesh = load_mesh_file(MESH_DIR / name)
        return mesh, choose_crease(dihedral_angles(mesh.positions, mesh.faces))

    _, bunny = choice("bunny.ply")
    assert bunny.smooth and bunny.edges > 20_000
    part, cad = choice("featuretype.STL")
    angles = dihedral_angles(part.positions, part.faces)
    assert not angles[(angles > 15.0) & (angles < 45.0)].size  # the part's empty gap ...
    assert 15.0 < cad.angle < 45.0                               # ... holds the crease
    assert cad.features == (angles > 15.0).sum() >= (angles > 80.0).sum() > 1000  # all beyond
    disk, cad = choice("fandisk.obj")
    assert 30.0 < cad.angle < 80.0 and cad.features > 400
    # its file's normals are one per shared vertex: smoothed over every feature edge
    assert smoothed_features(disk.positions, disk.faces, cad.angle) == cad.features


@pytest.mark.parametrize("angles, expected", [
    ([], NO_SPLIT),                           # a soup: no manifold edge
    ([1.0] * 100, NO_SPLIT),                  # all smooth
    ([1.0] * 100 + [90.0] * 2, NO_SPLIT),     # two sharp edges of a hundred: noise
    ([1.0] * 100 + [90.0] * 12, 47.5),        # a clean gap from 20 to 75: its middle
])
def test_the_rule_on_plain_distributions(angles, expected):
    assert choose_crease(np.array(angles)).angle == expected
