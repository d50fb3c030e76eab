"""`shadelab bench`: the quick matrix end to end, its metrics, its bookkeeping.

Timings are printed by the bench, never asserted here: only that they are
sane numbers (positive, ordered quartiles).
"""

import csv
import json
import math

import numpy as np
import pytest
from PIL import Image

import app.bench.run as bench_run
from app.bench import main as bench_main
from app.bench.machine import SINGLE_SAMPLED
from app.bench.matrix import PRESETS, bench_scene, cells, rings_for_faces, sphere_faces
from app.bench.metrics import error_stats, flip_map, interior
from app.bench.recommend import recommend
from app.bench.timing import timer_verdict
from app.cli import main as cli_main
from app.geometry.shapes import make_shape
from app.scene.contract import MODES

QUICK = PRESETS["quick"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One real `shadelab bench matrix --quick`, through the CLI."""
    out = tmp_path_factory.mktemp("bench")
    rc = cli_main(["bench", "matrix", "--quick", "--out", str(out)])
    doc = json.loads((out / "cells.json").read_text())
    with (out / "cells.csv").open() as f:
        rows = list(csv.DictReader(f))
    return rc, out, doc, rows


@pytest.mark.slow
def test_quick_run_writes_every_output(quick_run):
    rc, out, doc, rows = quick_run
    assert rc == 0
    planned = len(QUICK.modes) * len(QUICK.rings) * len(QUICK.shininess) * len(QUICK.sizes)
    assert len(rows) == len(doc["cells"]) == planned == doc["meta"]["cells_planned"]
    assert doc["meta"]["complete"] is True
    summary = (out / "summary.md").read_text()
    assert "## Recommendation" in summary and "| faces | mode | ms median" in summary
    assert SINGLE_SAMPLED in summary  # issue 24: a measurement says it is single-sampled
    assert all(f"## {w}x{h}" in summary for w, h in QUICK.sizes)
    plot = Image.open(out / "pareto.png")
    strip = Image.open(out / "strip.png")
    assert plot.size[0] > 800 and plot.size[1] > 600
    # 7 tiles (reference, three modes, three heat maps) of the smallest size per row
    w, h = min(QUICK.sizes, key=lambda s: s[0] * s[1])
    assert strip.size[0] >= 7 * w and strip.size[1] >= h
    assert np.asarray(strip.convert("RGB")).std() > 10


@pytest.mark.slow
def test_quick_run_values_are_sane(quick_run):
    _, _, doc, rows = quick_run
    for cell in doc["cells"]:
        numbers = [v for v in cell.values() if isinstance(v, float)]
        assert all(math.isfinite(v) for v in numbers), cell
        assert 0 < cell["ms_p25"] <= cell["ms_median"] <= cell["ms_p75"] <= cell["ms_max"]
        assert cell["frames"] == QUICK.frames
        assert 0 <= cell["total_flip"] <= 1 and 0 <= cell["shading_flip"] <= 1
        assert 0 <= cell["shading_mean_abs"] <= cell["shading_max_abs"] <= 255
        assert 0 < cell["fragments"] <= cell["pixels"]
        # whatever the normal encoding: one fixed-size record per vertex, three u4 indices per face
        assert cell["vertex_bytes"] % cell["vertices"] == 0 and cell["vertex_bytes"] >= 12 * cell["vertices"]
        assert cell["index_bytes"] == cell["faces"] * 12
        assert cell["faces"] == sphere_faces(cell["rings"])
    # the CSV holds the same cells as the JSON
    assert [(r["mode"], int(r["faces"]), float(r["shininess"])) for r in rows] == \
        [(c["mode"], c["faces"], c["shininess"]) for c in doc["cells"]]


@pytest.mark.slow
def test_quick_run_counts_evaluations_where_each_mode_lights(quick_run):
    cells = quick_run[2]["cells"]
    for cell in cells:
        expected = {"flat": cell["faces"], "gouraud": 2 * cell["vertices"],  # two-sided: front and back
                    "phong": cell["fragments"]}[cell["mode"]]
        assert cell["evaluations"] == expected, cell


@pytest.mark.slow
def test_quick_run_error_falls_with_tessellation_and_phong_is_most_accurate(quick_run):
    cells = sorted(quick_run[2]["cells"], key=lambda c: c["faces"])
    for w, h in QUICK.sizes:
        for n in QUICK.shininess:
            here = [c for c in cells if c["shininess"] == n and (c["width"], c["height"]) == (w, h)]
            for mode in QUICK.modes:
                errors = [c["shading_flip"] for c in here if c["mode"] == mode]
                assert errors == sorted(errors, reverse=True), (mode, n, w, h, errors)
            by_mode = {c["mode"]: c["shading_flip"] for c in here if c["rings"] == QUICK.rings[-1]}
            assert by_mode["phong"] < by_mode["gouraud"] < by_mode["flat"], by_mode


@pytest.mark.slow
def test_quick_run_says_llvmpipe_timer_queries_are_not_frame_times(quick_run):
    _, _, doc, rows = quick_run
    timer = doc["meta"]["gpu_timer"]
    assert timer["meaningful"] is False and "llvmpipe" in timer["reason"]
    assert all(r["gpu_ms"] == "" for r in rows) and all(c["gpu_ms"] is None for c in doc["cells"])


@pytest.mark.slow
def test_quick_run_recommends_per_size(quick_run):
    rec = quick_run[2]["recommendation"]
    assert set(rec["sizes"]) == {f"{w}x{h}" for w, h in QUICK.sizes}
    for size in rec["sizes"].values():
        pick = size["cheapest"]
        assert pick is None or pick["error"] <= rec["budget"]
        assert [t["faces"] for t in size["crossover"]["table"]] == [sphere_faces(r) for r in QUICK.rings]


@pytest.mark.slow
def test_quick_run_records_the_machine_with_every_cell(quick_run):
    _, out, doc, rows = quick_run
    machine = doc["meta"]["machine"]
    renderer = machine["gl"]["GL_RENDERER"]
    assert renderer and machine["cpu"] and machine["cpu_count"] >= 1
    assert {"python", "numpy", "moderngl", "flip-evaluator", "matplotlib"} <= set(machine["versions"])
    for row in [*rows, *doc["cells"]]:  # a CSV row alone says where it was measured
        assert row["gl_renderer"] == renderer and row["gl_version"] == machine["gl"]["GL_VERSION"]
        assert machine["cpu"] in row["cpu"] and f"numpy {machine['versions']['numpy']}" in row["versions"]
    summary = (out / "summary.md").read_text()
    assert renderer in summary and machine["cpu"] in summary and "moderngl" in summary


def test_ctrl_c_keeps_the_cells_done(tmp_path, monkeypatch):
    real, calls = bench_run.measure_cell, []

    def interrupted_after_four(*args, **kwargs):
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(bench_run, "measure_cell", interrupted_after_four)
    rc = bench_main(["--quick", "--faces", "80", "--sizes", "64x48", "--shininess", "8,64",
                     "--out", str(tmp_path)])
    assert rc == 130
    doc = json.loads((tmp_path / "cells.json").read_text())
    assert doc["meta"]["complete"] is False and len(doc["cells"]) == 4
    assert len((tmp_path / "cells.csv").read_text().splitlines()) == 1 + 4
    assert "interrupted: 4 of 6 cells done" in (tmp_path / "summary.md").read_text()


def test_an_existing_run_is_not_replaced_without_force(tmp_path, capsys):
    (tmp_path / "cells.csv").write_text("keep me")
    assert cli_main(["bench", "matrix", "--quick", "--out", str(tmp_path)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert (tmp_path / "cells.csv").read_text() == "keep me"


def test_fewer_than_thirty_frames_are_refused(tmp_path, capsys):
    assert cli_main(["bench", "matrix", "--frames", "10", "--out", str(tmp_path)]) == 2
    assert "at least 30" in capsys.readouterr().err


# ---------------------------------------------------------------- pieces


def test_the_presets_cover_the_issues_matrix():
    """Default: the sphere from ~80 to ~500k faces, n = 8, 64, 512, 512x512 and 1920x1080;
    quick is smaller and full larger."""
    default, full = PRESETS["default"], PRESETS["full"]
    faces = [sphere_faces(r) for r in default.rings]
    assert faces == sorted(faces) and faces[0] <= 100 and 400_000 <= faces[-1] <= 600_000
    assert max(b / a for a, b in zip(faces, faces[1:], strict=False)) <= 6  # no big gaps
    for plan in (default, full):
        assert {8.0, 64.0, 512.0} <= set(plan.shininess) and {(512, 512), (1920, 1080)} <= set(plan.sizes)
    for plan in PRESETS.values():
        assert plan.modes == ("flat", "gouraud", "phong") and plan.frames >= 30
    size = {name: len(cells(plan)) for name, plan in PRESETS.items()}
    assert size["quick"] < size["default"] < size["full"]
    assert max(full.rings) >= max(default.rings) and max(full.shininess) >= 512


def test_progress_weighs_cells_by_cost_and_shows_an_eta(monkeypatch):
    import io

    import app.bench.progress as progress

    now = [100.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: now[0])
    stream = io.StringIO()
    bar = progress.Progress([1.0, 1.0, 8.0], stream=stream)
    assert bar.eta() is None
    now[0] += 4.0
    bar.advance("first")  # 1 of 10 cost units in 4 s: 36 s left, not 2 cells x 4 s
    assert bar.eta() == pytest.approx(36.0)
    now[0] += 4.0
    bar.advance("second")
    assert bar.eta() == pytest.approx(32.0)
    now[0] += 32.0
    bar.advance("third")
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("[") and "1/3 cells" in lines[0] and "ETA 0:36" in lines[0]
    assert "3/3 cells" in lines[-1] and "0:40 elapsed" in lines[-1] and "ETA 0:00" in lines[-1]


@pytest.mark.parametrize("rings", [2, 5, 20, 354])
def test_the_face_count_formula_is_the_sphere_shapes(rings):
    mesh = make_shape("sphere", {"segments": 2 * rings, "rings": rings})
    assert len(mesh.faces) == sphere_faces(rings)
    assert rings_for_faces(sphere_faces(rings)) == rings


def test_bench_scene_has_a_point_and_a_spot_light():
    scene = bench_scene(10, 512.0)
    assert [light.type for light in scene.lights] == ["point", "spot"]
    assert scene.objects[0].material.shininess == 512.0 and scene.camera is not None


def test_interior_drops_the_silhouette_band():
    a = np.zeros((7, 7), bool)
    a[1:6, 1:6] = True
    b = a.copy()
    b[1, 1] = False
    inside = interior(a, b)
    expected = np.zeros((7, 7), bool)
    expected[2:5, 2:5] = True
    expected[2, 2] = False  # its neighbour (1, 1) is covered in only one image
    assert (inside == expected).all()


def test_error_stats_on_known_differences():
    ref = np.zeros((2, 2, 3), np.uint8)
    test = ref.copy()
    test[0, 0] = [3, 0, 0]
    test[1, 1] = [0, 2, 0]
    s = error_stats(ref, test)
    assert s["mean_abs"] == pytest.approx(5 / 12) and s["max_abs"] == 3
    assert s["share_off"] == 0.25  # only (0, 0) is off by more than 2
    assert s["psnr"] == pytest.approx(10 * math.log10(255**2 / (13 / 12)))
    assert error_stats(ref, ref)["psnr"] is None  # identical: no finite PSNR, never inf


def test_flip_on_the_cropped_difference_equals_flip_on_the_whole_image():
    import flip_evaluator

    rng = np.random.default_rng(1)
    ref = np.full((160, 200, 3), 40, np.uint8)
    test = ref.copy()
    test[70:90, 120:150] = rng.integers(0, 255, (20, 30, 3))
    full, _, _ = flip_evaluator.evaluate(ref / 255.0, test / 255.0, "LDR", applyMagma=False)
    cropped = flip_map(ref, test)
    np.testing.assert_allclose(cropped, full[..., 0], atol=1e-6)
    assert cropped.max() > 0.1 and (flip_map(ref, ref) == 0).all()


def test_timer_verdict():
    assert timer_verdict("llvmpipe (LLVM 15.0.6, 256 bits)", 50.0, 49.0)[0] is False
    assert timer_verdict("NVIDIA GeForce RTX 4090/PCIe/SSE2", 5.0, 4.6)[0] is True
    assert timer_verdict("Some GPU", 1.0, 0.2)[0] is True  # a light frame: wall adds overhead
    assert timer_verdict("Some GPU", 50.0, 0.1)[0] is False  # next to nothing: not the frame


def _row(mode, faces, ms, flip, shininess=8.0, evaluations=0):
    return {"mode": mode, "faces": faces, "ms_median": ms, "object_flip": flip, "total_flip": flip / 2,
            "shininess": shininess, "width": 10, "height": 10, "evaluations": evaluations,
            "fragments": 60}


def test_recommendation_picks_the_cheapest_within_budget_and_the_crossover():
    rows = [_row("flat", 100, 1.0, 0.2), _row("gouraud", 100, 1.1, 0.06, evaluations=20),
            _row("phong", 100, 3.0, 0.04, evaluations=60), _row("gouraud", 400, 2.0, 0.03, evaluations=80),
            _row("phong", 400, 1.9, 0.01, evaluations=60),
            _row("gouraud", 400, 2.0, 0.07, shininess=512.0, evaluations=80),
            _row("phong", 400, 1.9, 0.02, shininess=512.0, evaluations=60)]
    rec = recommend(rows, budget=0.05)["sizes"]["10x10"]
    # gouraud at 400 is cheaper than phong at 100 but fails the budget at shininess 512
    assert (rec["cheapest"]["mode"], rec["cheapest"]["faces"]) == ("phong", 400)
    assert rec["crossover"]["by_time"] == 400 and rec["crossover"]["by_evaluations"] == 400
    assert recommend(rows, budget=0.001)["sizes"]["10x10"]["cheapest"] is None
    # the budget is on the object's ꟻLIP unless told otherwise: the whole image's is diluted
    lenient = recommend(rows, budget=0.05, metric="total_flip")["sizes"]["10x10"]["cheapest"]
    assert (lenient["mode"], lenient["faces"]) == ("gouraud", 100)
    lines = recommend(rows, budget=0.05)["lines"]
    assert "ꟻLIP over the object" in lines[0] and "Gouraud's frame takes 1.05x Phong's" in lines[1]


def test_the_object_region_is_the_total_without_the_agreed_background():
    from app.bench.metrics import accuracy

    ref = np.zeros((40, 40, 3), np.uint8)
    covered = np.zeros((40, 40), bool)
    covered[10:30, 10:30] = True
    ref[covered] = 200
    test, test_covered = ref.copy(), covered.copy()
    test[10:30, 29] = 0  # the test image misses the object's last column: geometry error
    test_covered[10:30, 29] = False
    test[15:25, 15:25] = 190  # and shades a patch differently inside
    row, _ = accuracy(ref, covered, test, test_covered)
    union = int(covered.sum())
    assert row["object_mean_abs"] == pytest.approx(row["total_mean_abs"] * ref.size / (union * 3))
    # ꟻLIP's filters spread some error onto the background next to the silhouette
    assert row["total_flip"] < row["object_flip"] <= row["total_flip"] * 1600 / union
    assert row["object_max_abs"] == 200 and row["shading_max_abs"] == 10  # the band holds the miss
    assert row["coverage_mismatch"] == 20


def test_pareto_front_keeps_the_cells_nothing_beats():
    from app.bench.plot import pareto_front

    points = [(1.0, 0.5), (2.0, 0.6), (2.0, 0.1), (3.0, 0.2), (5.0, 0.01), (0.5, 0.9)]
    assert pareto_front(points) == [(0.5, 0.9), (1.0, 0.5), (2.0, 0.1), (5.0, 0.01)]


def test_timing_interleaves_meshes_in_rounds(monkeypatch):
    """Each mesh's frames are spread over rounds that visit every mesh, modes round-robin within."""
    from app.adaptive.timing import TimingLoop

    drawn = []
    timer = object.__new__(TimingLoop)  # no GL: frame() is replaced
    monkeypatch.setattr(TimingLoop, "frame", lambda self, mode, renderer=None, camera=None:
                        drawn.append((renderer, mode)) or (float(len(drawn)), 0.0))
    blocks = []
    times = timer.time_interleaved({"a": "A", "b": "B"}, ("flat", "phong"), frames=7, warmup=2, rounds=3,
                                   on_block=lambda key, n: blocks.append((key, n)))
    # first visit: 2 untimed + 3 timed; later visits: 1 untimed + 2 timed
    assert blocks == [("a", 5), ("b", 5), ("a", 3), ("b", 3), ("a", 3), ("b", 3)]
    assert len(drawn) == 2 * sum(n for _, n in blocks)
    assert [r for r, _ in drawn[:10]] == ["A"] * 10 and drawn[10][0] == "B"
    assert [m for _, m in drawn[:4]] == ["flat", "phong", "flat", "phong"]
    for key in "ab":
        assert all(len(times[key][mode].wall_ms) == 7 for mode in ("flat", "phong"))
    # the samples of "a" come from all three of its visits, the untimed frames left out
    assert times["a"]["flat"].wall_ms.tolist() == [5.0, 7.0, 9.0, 23.0, 25.0, 35.0, 37.0]


def test_round_robin_warms_up_then_calls_each_run_once_a_round():
    from app.adaptive.timing import round_robin

    calls = []
    runs = {k: (lambda k=k: calls.append(k) or len(calls)) for k in "xyz"}
    got = round_robin(runs, frames=3, warmup=2)
    assert calls == list("xyz") * 5
    assert got == {"x": [7, 10, 13], "y": [8, 11, 14], "z": [9, 12, 15]}  # warm-up left out


def test_frame_stats_are_the_percentiles_of_the_samples():
    from app.adaptive.timing import FrameStats

    stats = FrameStats.of([4.0, 1.0, 3.0, 2.0, 5.0])
    assert (stats.median, stats.p25, stats.p75, stats.min, stats.max) == (3.0, 2.0, 4.0, 1.0, 5.0)
    assert stats.frames == 5 and stats.mean == 3.0 and stats.p90 == pytest.approx(4.6)
    assert stats.columns("median", "p25") == {"ms_median": 3.0, "ms_p25": 2.0, "frames": 5}


@pytest.mark.slow
def test_normals_bench_quick(tmp_path):
    assert bench_main(["normals", "--quick", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "normals.json").read_text())["rows"]
    methods = {r["method"] for r in rows}
    assert {"uniform", "area", "angle", "trimesh (angle)"} <= methods
    angle = [r for r in rows if r["method"] == "angle"]
    assert [r["mean_deg"] for r in angle] == sorted((r["mean_deg"] for r in angle), reverse=True)
    # trimesh's normals are angle-weighted too: the same errors
    peer = [r for r in rows if r["method"] == "trimesh (angle)"]
    assert [r["max_deg"] for r in peer] == pytest.approx([r["max_deg"] for r in angle], rel=1e-6)
    crease = {r["method"].split("(")[1].rstrip(")"): r for r in rows
              if r["method"].startswith("split_creases")}
    assert set(crease) == {"sphere", "cube"} and all(r["ms_median"] > 0 for r in crease.values())
    # the smooth sphere splits nothing; the cube splits along its 12 edges
    assert crease["sphere"]["out_vertices"] == crease["sphere"]["vertices"]
    assert crease["cube"]["out_vertices"] > crease["cube"]["vertices"]
    assert (tmp_path / "normals.md").read_text().count("|") > 20


def test_normals_bench_ctrl_c_keeps_the_sizes_done(tmp_path, monkeypatch):
    import app.bench.normals_bench as normals_bench

    real, calls = normals_bench.weighting_rows, []

    def interrupted_on_the_second(target):
        calls.append(target)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(target)

    monkeypatch.setattr(normals_bench, "weighting_rows", interrupted_on_the_second)
    assert bench_main(["normals", "--quick", "--out", str(tmp_path)]) == 130
    doc = json.loads((tmp_path / "normals.json").read_text())
    assert doc["meta"]["interrupted"] is True and {r["faces"] for r in doc["rows"]} == {960}
    assert len((tmp_path / "normals.csv").read_text().splitlines()) == 1 + len(doc["rows"])


def test_peers_bench_ctrl_c_keeps_the_sizes_done(tmp_path, monkeypatch):
    import app.bench.peers as peers

    calls = []

    def one_size_then_interrupted(rings, size, frames, warmup):
        calls.append(size)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return [{"peer": "shadelab", "renderer": "r", "aa": "off", "ms_median": 1.0, "ms_p25": 0.9,
                 "ms_p75": 1.1, "frames": frames}]

    monkeypatch.setattr(peers, "time_peers", one_size_then_interrupted)
    rc = bench_main(["peers", "--faces", "80", "--sizes", "64x48,32x32", "--out", str(tmp_path)])
    assert rc == 130
    doc = json.loads((tmp_path / "peers.json").read_text())
    assert doc["meta"]["interrupted"] is True and [r["size"] for r in doc["rows"]] == ["64x48"]
    assert "| 64x48 |" in (tmp_path / "peers.md").read_text()


def test_a_peer_worker_gone_before_close_is_no_crash():
    import subprocess
    import sys

    from app.bench.peers import Peer

    peer = object.__new__(Peer)  # a worker that exited at once, as Ctrl-C leaves one
    peer.info, peer._pending = {"error": "gone"}, b""
    peer.proc = subprocess.Popen([sys.executable, "-c", "pass"], stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE)
    peer.proc.stdout.read()
    peer.proc.stdin.close()  # writing "quit" now fails
    peer.proc.poll = lambda: None  # as if not reaped yet
    assert peer.close() == {"error": "gone"}


@pytest.mark.slow
def test_full_preset_times_every_shininess_on_its_own(tmp_path):
    """--full's time_each_shininess: each exponent gets its own frames (the default shares them)."""
    args = ["--faces", "80", "--sizes", "64x48", "--shininess", "8,512", "--modes", "phong"]
    assert bench_main(["--full", *args, "--out", str(tmp_path / "full")]) == 0
    assert bench_main([*args, "--out", str(tmp_path / "default")]) == 0
    for name, shared in (("full", False), ("default", True)):
        cells = json.loads((tmp_path / name / "cells.json").read_text())["cells"]
        assert len(cells) == 2
        same = all(cells[0][k] == cells[1][k] for k in ("ms_median", "ms_p25", "ms_p75", "ms_min", "ms_max"))
        assert same is shared, name


@pytest.mark.parametrize("faces", [12, 1200, 50_000])
def test_grid_cube_is_a_closed_cube_with_twelve_creased_edges(faces):
    from app.bench.normals_bench import grid_cube
    from app.geometry.normals import split_creases

    positions, tris = grid_cube(faces)
    n = round((faces / 12) ** 0.5)
    assert len(tris) == 12 * n * n and np.abs(positions).max() == 1.0
    assert len(positions) == 6 * n * n + 2  # closed, welded: V - E + F = 2
    out, _, normals = split_creases(positions, tris, 30.0)
    # each of the 12 edges' n - 1 inner vertices doubles, each of the 8 corners triples
    assert len(out) == len(positions) + 12 * (n - 1) + 8 * 2
    assert np.allclose(np.abs(normals).max(axis=1), 1.0)  # every normal is a side's axis


@pytest.mark.slow
def test_peers_bench_times_shadelab_and_reports_each_peer(tmp_path):
    from app.bench.peers import PEERS

    rc = bench_main(["peers", "--faces", "80", "--sizes", "64x48", "--frames", "30", "--out", str(tmp_path)])
    assert rc == 0
    rows = {r["peer"]: r for r in json.loads((tmp_path / "peers.json").read_text())["rows"]}
    assert set(rows) == set(PEERS)
    for name in PEERS[:-2]:
        assert rows[name]["frames"] == 30 and rows[name]["ms_median"] > 0, rows[name]
        assert rows[name]["image_mean"] > 0  # it drew something
    # flat lights each face once; Gouraud each vertex twice (the bench scene is two-sided)
    assert rows["shadelab-flat"]["evaluations"] == 80 == rows["shadelab-flat"]["faces"]
    assert rows["shadelab-flat"]["per"] == "face"
    assert rows["shadelab-gouraud"]["evaluations"] == 2 * rows["shadelab-gouraud"]["vertices"]
    doc = json.loads((tmp_path / "peers.json").read_text())
    ratio = doc["ratios"][0]["Phong / hand-written"]
    assert ratio["p25"] <= ratio["median"] <= ratio["p75"]
    expected = np.median(np.array(rows["shadelab"]["ms_rounds"]) / np.array(rows["handwritten"]["ms_rounds"]))
    assert ratio["median"] == pytest.approx(expected)
    assert "| Phong / hand-written |" in (tmp_path / "peers.md").read_text()
    assert set(doc["flat_crossover"]) == {"64x48"}  # 80 faces or None: whichever was faster
    assert "Flat path crossover" in (tmp_path / "peers.md").read_text()
    # the bench sphere is closed and seen from outside: culled, one fragment a visible sample
    assert rows["shadelab"]["culled"] == 1 and rows["shadelab"]["overdraw"] <= 1.05
    assert rows["shadelab-unculled"]["culled"] == 0 and rows["shadelab-unculled"]["overdraw"] > 1.05
    assert "| Phong / Phong unculled |" in (tmp_path / "peers.md").read_text()
    assert "Fragments shaded per visible sample" in (tmp_path / "peers.md").read_text()
    for name in ("pyrender", "pyvista"):  # optional: timed where installed, else says why
        assert rows[name].get("frames") == 30 or "not installed" in rows[name]["error"], rows[name]


# ---------------------------------------------------------------- the command line


@pytest.mark.parametrize("argv", [["bench", "--help"], ["bench", "-h"], ["bench", "matrix", "--help"]])
def test_bench_help_prints_the_bench_usage(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli_main(argv)
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "usage: shadelab bench [matrix]" in out and "--quick" in out and "--budget" in out
    if argv[1] != "matrix":  # the overview names every benchmark
        assert all(f"shadelab bench {name}" in out for name in ("normals", "peers", "variants"))


def test_bench_options_first_reach_the_bench(monkeypatch):
    """`shadelab bench --quick ...` (no benchmark named) is the matrix's, not the top parser's."""
    import app.bench.command as command

    seen = []
    monkeypatch.setattr(command, "matrix_command", lambda argv: seen.append(argv) or 0)
    assert cli_main(["bench", "--quick", "--out", "x"]) == 0
    assert seen == [["--quick", "--out", "x"]]


@pytest.mark.parametrize("bench", ["matrix", "normals", "peers", "variants", "viewer"])
def test_every_bench_takes_out_and_the_platforms_backends(bench, capsys):
    with pytest.raises(SystemExit):
        bench_main([bench, "--help"])
    out = capsys.readouterr().out
    assert "--out" in out
    if "--backend" in out:  # the README's backends, not the module's own list
        assert "{auto,egl,osmesa}" in out


def test_variants_out_writes_its_tables_command_and_machine(tmp_path, capsys):
    argv = ["bench", "variants", "--size", "48x32", "--faces", "300", "--frames", "1", "--warmup", "0",
            "--only", "memory", "--out", str(tmp_path)]
    assert cli_main(argv) == 0
    printed = capsys.readouterr().out
    md = (tmp_path / "variants.md").read_text()
    table = [line for line in printed.splitlines() if line.startswith("| this renderer")]
    assert len(table) == 1 and table[0] in md  # the printed table, unchanged
    assert f"- command: `shadelab bench variants {' '.join(argv[2:])}`" in md
    assert SINGLE_SAMPLED in md
    assert "- OpenGL: " in md and "load average" in md and "- CPU: " in md
    assert cli_main(argv) == 2  # a previous run's file is kept without --force
    assert cli_main([*argv, "--force"]) == 0


def test_viewer_markdown_is_the_table_with_the_window_layer_and_machine():
    from app.bench.viewer import markdown

    modes = {m: {"median_ms": 4.0 + i, "p90_ms": 6.0, "offscreen_median_ms": 3.0 + i / 2,
                 "unculled_median_ms": 5.0 + i, "culled_over_unculled": 0.9}
             for i, m in enumerate(MODES)}
    report = {"scene": "s.toml", "frames": 5, "hud": False,
              "window": {"framebuffer": [160, 120], "renderer": "R", "modes": modes},
              "headless": {"backend": "egl", "renderer": "R",
                           "modes": {m: {"median_ms": 2.5} for m in MODES}}}
    machine = {"command": "shadelab bench viewer", "cpu": "C", "cpu_count": 2, "platform": "P",
               "versions": {}, "date": "D", "commit": "abc1234", "load_average_start": [1.0, 1.0, 1.0]}
    md = markdown(report, machine)
    # layer = window - FBO; then the unculled window frame and the paired ratio
    assert "| phong | 6.00 | 6.00 | 167 | 4.00 | +2.00 | 7.00 | 0.90 | 2.50 |" in md
    assert "commit abc1234" in md and "- command: `shadelab bench viewer`" in md


def test_a_missed_budget_names_the_closest_cell_by_its_worst_case_in_plain_words():
    rows = [_row("gouraud", 400, 2.0, 0.03, evaluations=80), _row("phong", 400, 1.9, 0.01, evaluations=60),
            _row("gouraud", 400, 2.0, 0.07, shininess=512.0, evaluations=80),
            _row("phong", 400, 1.9, 0.02, shininess=512.0, evaluations=60)]
    rec = recommend(rows, budget=0.001)
    # phong's best case is 0.01 (n=8); its worst, 0.02 at n=512, is what misses the budget
    assert rec["sizes"]["10x10"]["closest"] == {"mode": "phong", "faces": 400, "error": 0.02,
                                                "shininess": 512.0}
    assert "whose worst case is 0.020 (at n=512)" in rec["lines"][0]
    assert "Gouraud draws a frame faster than Phong below 400 faces and not from there on" in rec["lines"][1]
    assert "stops being cheaper" not in " ".join(rec["lines"])


def test_a_custom_matrix_is_not_labelled_as_a_preset():
    from app.bench.command import build_plan, parser

    assert build_plan(parser().parse_args([])).name == "default"
    assert build_plan(parser().parse_args(["--quick"])).name == "quick"
    assert build_plan(parser().parse_args(["--modes", "phong"])).name.startswith("custom")


def test_every_bench_option_has_help_text():
    import inspect
    import re

    from app.bench import command, normals_bench, peers, variants, viewer

    # the sub-commands build their parsers inside their functions: read every add_argument call
    for module in (command, normals_bench, peers, variants, viewer):
        source = inspect.getsource(module)
        calls = re.findall(r"add_argument\((.*?)\)\n", source, re.S)
        assert len(calls) == source.count("add_argument("), module.__name__
        assert [c for c in calls if "help=" not in c] == [], module.__name__
    assert all(action.help for action in command.parser()._actions)


def test_no_strip_label_is_wider_than_its_panel():
    from PIL import ImageFont

    from app.bench.strip import StripRow, title_font

    side = min(min(s) for s in PRESETS["quick"].sizes + PRESETS["default"].sizes)  # 160
    img = np.zeros((side, side, 3), np.uint8)
    row = StripRow(499_000, 512.0, img)
    for mode in ("flat", "gouraud", "phong"):
        row.add(mode, img, np.full((side, side), 0.123))
    font = ImageFont.load_default(size=max(12, side // 20))  # as images.labelled_strip draws
    assert all(8 + font.getlength(label) <= side for label in row.labels()), row.labels()
    strip = row.image()
    assert 8 + title_font().getlength(row.heading()) <= strip.shape[1]
    assert strip.shape[1] == 7 * side + 6 * 4


def test_guards_bench_times_each_guard_plain_against_the_shipped_equation(capsys):
    """A tiny run of `python -m app.bench.guards` (the figures come from the full-size run):
    every variant compiles, and each really differs from the shipped lighting.glsl."""
    import tempfile
    from pathlib import Path

    from app.bench import guards

    with tempfile.TemporaryDirectory() as tmp:
        dirs = guards.variant_dirs(Path(tmp))
        texts = {name: (d / "lighting.glsl").read_text() for name, d in dirs.items()}
    assert len(set(texts.values())) == len(texts)  # no patch silently missed
    assert "return normalize(v);" in texts["plain safe_normalize"]
    assert guards.main(["--faces", "100", "--sizes", "32x24", "--frames", "1", "--warmup", "0"]) == 0
    out = capsys.readouterr().out
    for name in dirs:
        assert f"| 32x24 | {name} |" in out


def test_the_flat_crossover_is_the_fewest_faces_from_which_the_vertex_path_keeps_winning():
    from app.bench.peers_report import FLAT_PATHS_RATIO, flat_crossover

    def cell(size, faces, median):
        return {"size": size, "faces": faces, FLAT_PATHS_RATIO: {"median": median}}

    ratios = [cell("512x512", 20_000, 1.2), cell("512x512", 100_000, 0.9), cell("512x512", 500_000, 0.8),
              cell("1920x1080", 20_000, 0.9), cell("1920x1080", 500_000, 1.1),
              cell("64x64", 20_000, 0.95), cell("64x64", 500_000, 0.7)]
    assert flat_crossover(ratios) == {"512x512": 100_000, "1920x1080": None, "64x64": 20_000}


@pytest.mark.slow
def test_bench_overdraw_measures_culling_and_the_pre_pass_on_every_scene(tmp_path):
    """A tiny run of `shadelab bench overdraw`: every scene's row, culling taking a closed
    convex sphere to one fragment a visible sample, the bundled scene in every mode."""
    from tests.support.cli import shadelab

    r = shadelab("bench", "overdraw", "--sizes", "64x48", "--frames", "1", "--out", "od",
                 cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "od" / "overdraw.json").read_text())
    rows = {(row["scene"], row["mode"]): row for row in report["rows"]}
    assert len(rows) == 5 + 3
    sphere = rows[("sphere 20k", "phong")]["overdraw"]
    assert sphere["plain"] > 1.1 and sphere["culled"] <= 1.05 and sphere["culled + pre-pass"] <= 1.01
    assert {m for s, m in rows if s == "bundled scene"} == {"flat", "gouraud", "phong"}
    assert "Pre-pass break-even" in (tmp_path / "od" / "overdraw.md").read_text()
    assert SINGLE_SAMPLED in (tmp_path / "od" / "overdraw.md").read_text()


def test_bench_autos_scene_files_read_back_as_the_scenes_it_times(tmp_path):
    """`bench auto` writes each scene as TOML for the child `shadelab render`: every one
    parses back to the scene it times (an integer written as 0.0 was refused)."""
    from app.bench.auto_runs import toml_text
    from app.bench.auto_scenes import DEFAULT, auto_scenes, scene_data
    from app.resources import bundled_meshes
    from app.scene.parse import load_scene

    for i, (spec, scene) in enumerate(auto_scenes(DEFAULT, specs=True)):
        path = tmp_path / f"scene{i}.toml"
        path.write_text(toml_text(scene_data(*spec, base=bundled_meshes())))
        read = load_scene(path)
        assert read.render.samples == scene.render.samples == 0
        assert read.objects[0].material.shininess == scene.objects[0].material.shininess
