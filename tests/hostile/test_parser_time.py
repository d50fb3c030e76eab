"""Small files that took minutes: work that grew with the square of a structure in the file
(an OBJ's materials, a glTF's node chain; scene files' dotted keys are in test_io.py).

Each is either read in time that grows with the file, or refused in one line before the
reader starts. Subprocesses are watched by CPU seconds (tests/support/cli.py), so a
regression to the old quadratic time fails on its budget instead of stalling the suite.
"""

import base64
import json

import numpy as np
import pytest
import trimesh

from tests.hostile.test_mesh_files import TRIANGLE, assert_refused
from tests.support.cli import python

pytestmark = pytest.mark.slow


def usemtl_obj(names: list[str]) -> str:
    lines = [f"v {i % 7} {i % 5} {i % 3}" for i in range(len(names) + 2)]
    for i, name in enumerate(names):
        lines += [f"usemtl {name}", f"f {i + 1} {i + 2} {i + 3}"]
    return "\n".join(lines) + "\n"


def test_an_obj_naming_too_many_materials_is_refused_before_trimesh(tmp_path):
    # 200,000 materials in 4.6 MB: trimesh makes a mesh of each, searching the names of
    # those before for a free one (4,000 took 6 s; this would take hours)
    (tmp_path / "mats.obj").write_text(usemtl_obj([f"m{i}" for i in range(200_000)]))
    assert_refused(tmp_path, "mats.obj", "200,000 materials", "over the limit of 1,024")


def test_many_usemtl_lines_of_few_materials_pass_the_check():
    from app.errors import StructureError
    from app.geometry.mesh_check import MAX_OBJ_MATERIALS, check_obj

    check_obj(usemtl_obj([f"m{i % MAX_OBJ_MATERIALS}" for i in range(20_000)]).encode())
    with pytest.raises(StructureError, match="1,025 materials"):
        check_obj(usemtl_obj([f"m{i}" for i in range(MAX_OBJ_MATERIALS + 1)]).encode())


def test_a_material_library_of_too_many_materials_is_refused_after_its_bytes_are_read(tmp_path):
    # trimesh builds every material a library defines (a 5.7 MB one of 200,000 took 9 s)
    from app.errors import MeshError
    from app.geometry.mesh_check import MAX_LIBRARY_MATERIALS
    from app.geometry.mesh_io import load_mesh_file

    (tmp_path / "big.mtl").write_text("".join(f"newmtl m{i}\nKd 0.5 0.5 0.5\n"
                                              for i in range(MAX_LIBRARY_MATERIALS + 1)))
    (tmp_path / "uses.obj").write_text("mtllib big.mtl\n" + usemtl_obj(["m5"]))
    with pytest.raises(MeshError, match="refers to big.mtl: its 16,385 newmtl lines are over"):
        load_mesh_file(tmp_path / "uses.obj")
    (tmp_path / "big.mtl").write_text("newmtl m5\nKd 0.5 0.5 0.5\n")
    assert len(load_mesh_file(tmp_path / "uses.obj").faces) == 1


def chain_gltf(depth: int) -> str:
    """A chain of `depth` nodes, each a child of the one before, moved 1 along x from its
    parent and drawing the same triangle."""
    nodes = [{"mesh": 0, "translation": [1.0, 0.0, 0.0],
              **({"children": [i + 1]} if i + 1 < depth else {})} for i in range(depth)]
    uri = "data:application/octet-stream;base64," + base64.b64encode(TRIANGLE).decode()
    return json.dumps({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36, "uri": uri}]})


def test_a_deep_gltf_node_chain_is_read_in_time_that_grows_with_it(tmp_path):
    # 5,000 nodes deep: each node's path was looked up again from the root (2,000 took
    # 75 s, growing faster than the square); one walk now, well under the CPU budget
    (tmp_path / "chain.gltf").write_text(chain_gltf(5000))
    code = ("from pathlib import Path; from app.geometry.mesh_io import load_mesh_file; "
            "m = load_mesh_file(Path('chain.gltf')); print(len(m.faces), m.positions[:, 0].max())")
    r = python(code, cwd=tmp_path, cpu_s=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["5000", "5001.0"]  # node k is k + 1 along x


def test_a_gltf_of_more_nodes_than_the_limit_is_refused_before_the_reader(tmp_path):
    # 200,000 nodes in 4.5 MB read in 15 s (linear, trimesh's per-node work): a few MB in
    # a few seconds means a bound on the count, checked on the JSON before trimesh
    from app.geometry.gltf_check import MAX_NODES

    (tmp_path / "wide.gltf").write_text(chain_gltf(MAX_NODES + 1))
    assert_refused(tmp_path, "wide.gltf", f"{MAX_NODES + 1:,} nodes", f"limit of {MAX_NODES:,}")


def test_the_one_walk_gives_trimesh_s_own_transforms(tmp_path):
    from app.geometry.mesh_io import _world_transforms

    rng = np.random.default_rng(5)
    doc = json.loads(chain_gltf(40))
    for node in doc["nodes"]:  # rotations, scales and translations, a mirror among them
        node.update(rotation=list(rng.normal(size=4) / 2), scale=list(rng.uniform(-2, 2, 3)),
                    translation=list(rng.normal(size=3)))
    scene = trimesh.load_scene(trimesh.util.wrap_as_stream(json.dumps(doc).encode()),
                               file_type="gltf")
    walked = _world_transforms(scene.graph)
    assert set(walked) == set(scene.graph.nodes_geometry)
    for node in scene.graph.nodes_geometry:
        matrix, geometry = scene.graph[node]
        assert walked[node][1] == geometry
        np.testing.assert_allclose(walked[node][0], matrix, rtol=1e-12, atol=1e-12)
