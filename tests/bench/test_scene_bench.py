"""`shadelab bench SCENE`: every mode and level per object and for the image, the references'
convergence, and the summary's pick within the budget (checked against the rows it wrote)."""

import pytest

from app.adaptive.ladder import ladder
from app.scene.parse import parse_scene


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


@pytest.mark.slow
def test_bench_scene_writes_every_mode_and_level_per_object_and_image(tmp_path, mesh_dir):
    import csv
    import json

    from app.bench import main as bench_main

    scene = tmp_path / "two.toml"
    scene.write_text('[camera]\neye = [0.0, 0.5, 5.0]\n[render]\nsize = [48, 36]\n'
                     '[[object]]\nmesh = "sphere"\ntranslate = [-1.0, 0.0, 0.0]\n'
                     f'[[object]]\nmesh = "{mesh_dir / "suzanne.ply"}"\ntranslate = [1.0, 0.0, 0.0]\n')
    out = tmp_path / "out"
    assert bench_main([str(scene), "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "scene.csv").open()))
    loaded = parse_scene({"object": [{"mesh": "sphere"}, {"mesh": str(mesh_dir / "suzanne.ply")}]})
    sphere, suzanne = (len(ladder(o)) for o in loaded.objects)
    assert len(rows) == 3 * (sphere + suzanne + max(sphere, suzanne))  # 3 modes per level
    by = {(r["scope"], r["mode"], int(r["level"])): float(r["object_flip"]) for r in rows}
    assert by[("object[0]", "phong", sphere - 1)] < by[("object[0]", "flat", 0)]
    notes = json.loads((out / "scene.json").read_text())["meta"]["references"]["48x36"]
    assert notes["object[0]"] == {"kind": "raycast"}
    assert notes["object[1]"]["kind"] == "supersampled 2x2"
    assert notes["object[1]"]["convergence"]["against"] == 4
    assert 0 <= notes["object[1]"]["convergence"]["flip"] < 0.5
    assert all((out / f).is_file() for f in ("scene.md", "pareto-object0.png", "pareto-image.png"))
    # the summary picks, per scope, the cheapest measured row within the budget (0.05)
    md = (out / "scene.md").read_text()
    for scope in ("object[0]", "object[1]", "image"):
        within = [r for r in rows if r["scope"] == scope and float(r["object_flip"]) <= 0.05]
        line = next(x for x in md.splitlines() if x.startswith(f"- 48x36 {scope}: "))
        if within:
            best = min(within, key=lambda r: float(r["ms_median"]))
            assert line.startswith(f"- 48x36 {scope}: {best['mode']}, {best['lod']}: "), line
        else:
            assert line.endswith("no mode or level meets it"), line


@pytest.mark.slow
def test_bench_takes_a_mesh_file_as_its_scene(tmp_path, mesh_dir):
    import csv

    from app.bench import main as bench_main

    out = tmp_path / "out"
    assert bench_main([str(mesh_dir / "suzanne.ply"), "--sizes", "48x36", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "scene.csv").open()))
    assert {r["scope"] for r in rows} == {"object[0]", "image"}
    assert {r["mode"] for r in rows} == {"flat", "gouraud", "phong"}


