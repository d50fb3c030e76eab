"""The decision cache: a hit for the same inputs, a miss when any input changes, corrupt
entries ignored and rewritten, concurrent writers, the size cap, and `render --mode auto`
reusing a decision."""

import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.adaptive import decision_cache as dc
from app.adaptive import render_auto as ra
from app.adaptive.decision import Choice, Decision
from app.adaptive.session import Session
from app.scene.parse import parse_scene
from tests.support import cli

GL = {"GL_RENDERER": "llvmpipe (LLVM 15.0.6, 256 bits)", "GL_VERSION": "4.5 Mesa 22.3.6"}
BUDGET = {"kind": "error", "flip": 0.05, "local": 0.1}
SIZE = (64, 48)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


def scene_with(mesh: Path | None = None, **changes):
    data = {"camera": {"eye": [0.0, 1.0, 4.0]},
            "light": [{"type": "point", "position": [2.0, 3.0, 4.0]}],
            "object": [{"mesh": str(mesh) if mesh else "sphere",
                        "material": {"shininess": changes.pop("shininess", 64.0)}}]}
    for key, value in changes.items():
        data[key] = value
    return parse_scene(data)


def key(scene=None, size=SIZE, budget=BUDGET, model="m1", gl=GL):
    return dc.decision_key(scene or scene_with(), size, budget, model, gl)


def decision(mode="gouraud") -> Decision:
    c = Choice(0, "sphere", mode, 2, "segments 32 rings 16", 960, 0.031, 0.07, 2.5, 9.0, True, 5)
    return Decision([c], dict(BUDGET), 2.5, 9.0, "default", {"total": 120.0})


def test_the_same_inputs_give_the_same_key_and_any_change_another(tmp_path, mesh_dir, monkeypatch):
    mesh = tmp_path / "suzanne.ply"
    mesh.write_bytes((mesh_dir / "suzanne.ply").read_bytes())
    base = key(scene_with(mesh))
    assert key(scene_with(mesh)) == base  # parsed again: same content, same key
    renamed = tmp_path / "renamed.ply"
    mesh.rename(renamed)
    assert key(scene_with(renamed)) == base  # a mesh is its content, not its name
    changed = {
        "light": key(scene_with(renamed, light=[{"type": "point", "position": [2.0, 3.0, 5.0]}])),
        "material": key(scene_with(renamed, shininess=65.0)),
        "camera": key(scene_with(renamed, camera={"eye": [0.0, 1.0, 4.5]})),
        "render": key(scene_with(renamed, render={"samples": 2})),  # the default is 4
        "size": dc.decision_key(scene_with(renamed), (65, 48), BUDGET, "m1", GL),
        "budget": dc.decision_key(scene_with(renamed), SIZE, {**BUDGET, "flip": 0.02}, "m1", GL),
        "local budget": dc.decision_key(scene_with(renamed), SIZE, {**BUDGET, "local": 0.2}, "m1", GL),
        "cost model": dc.decision_key(scene_with(renamed), SIZE, BUDGET, "m2", GL),
        "GL renderer": dc.decision_key(scene_with(renamed), SIZE, BUDGET, "m1",
                                       {**GL, "GL_RENDERER": "NVIDIA H100"}),
    }
    data = bytearray(renamed.read_bytes())
    data[-5] ^= 1  # one bit of one face index or coordinate
    renamed.write_bytes(bytes(data))
    changed["mesh file"] = key(scene_with(renamed))
    data[-5] ^= 1
    renamed.write_bytes(bytes(data))
    monkeypatch.setattr(dc, "__version__", "9.9.9")
    changed["version"] = key(scene_with(renamed))
    monkeypatch.undo()
    monkeypatch.setattr(dc, "_shaders_hash", lambda: "edited")
    changed["shaders"] = key(scene_with(renamed))
    monkeypatch.undo()
    assert key(scene_with(renamed)) == base
    assert base not in changed.values() and len(set(changed.values())) == len(changed)


def test_a_stored_decision_reads_back_equal():
    k = key()
    assert dc.load(k) is None  # a miss
    path = dc.store(k, decision(), {"measured": [{"flip": 0.03, "local": 0.06}]})
    assert path == dc.entry(k) and path.is_file()
    got, extra = dc.load(k)
    assert got == decision() and extra == {"measured": [{"flip": 0.03, "local": 0.06}]}


@pytest.mark.parametrize("content", [
    b"\x00\xff not json at all",
    b'{"format": 1, "key": "',                        # cut short by a crash
    b"[1, 2, 3]",
    b'{"format": 99, "key": "K", "decision": {}}',     # another format
    b'{"format": 1, "key": "another key", "decision": {}}',
    b'{"format": 1, "key": "K", "decision": {"objects": [{"mode": 3}]}}',  # not a decision
    "K-typed",                                         # a decision with a field of the wrong type
])
def test_a_corrupt_entry_is_a_miss_and_the_next_decision_replaces_it(content):
    k = key()
    dc.folder().mkdir(parents=True)
    if content == "K-typed":
        doc = {"format": dc.FORMAT, "key": k, "decision": decision().as_dict(), "extra": {}}
        doc["decision"]["objects"][0]["faces"] = "960"
        content = json.dumps(doc).encode()
    dc.entry(k).write_bytes(content.replace(b'"K"', json.dumps(k).encode()))
    assert dc.load(k) is None
    dc.store(k, decision())
    assert dc.load(k)[0] == decision()


def test_something_else_in_the_entrys_place_is_left_alone():
    k = key()
    dc.entry(k).mkdir(parents=True)
    assert dc.load(k) is None
    assert dc.store(k, decision()) is None  # not kept, no traceback
    assert dc.entry(k).is_dir()


def test_the_cache_keeps_at_most_its_cap_least_recently_used_out(monkeypatch):
    monkeypatch.setattr(dc, "MAX_ENTRIES", 3)
    keys = [key(size=(64 + i, 48)) for i in range(5)]
    for i, k in enumerate(keys[:3]):
        dc.store(k, decision())
        os.utime(dc.entry(k), (1000 + i, 1000 + i))
    assert dc.load(keys[0]) is not None  # used now: the newest
    dc.store(keys[3], decision())
    dc.store(keys[4], decision())
    left = {p.stem for p in dc.folder().glob("*.json")}
    assert left == {keys[0], keys[3], keys[4]}


WRITER = """
import sys
from app.adaptive import decision_cache as dc
from app.adaptive.decision import Choice, Decision
key, mode = sys.argv[1], sys.argv[2]
c = Choice(0, "sphere", mode, 2, "l", 960, 0.03, 0.07, 2.5, 9.0, True, 5)
d = Decision([c], {"kind": "error", "flip": 0.05, "local": 0.1}, 2.5, 9.0, "default", {"total": 1.0})
for _ in range(40):
    assert dc.store(key, d) is not None
    got = dc.load(key)
    assert got is not None and got[0].choices[0].mode in ("flat", "gouraud", "phong"), got
print("ok")
"""


@pytest.mark.slow
def test_concurrent_writers_of_one_key_never_break_it(tmp_path):
    """Four processes write (and read back) one entry at once, each its own decision: every
    read is a whole decision, and one of theirs is left."""
    k = key()
    env = cli.cli_env(SHADELAB_CACHE=str(tmp_path / "cache"))
    procs = [cli.start(argv=[cli.command()[0], "-c", WRITER, k, mode], cwd=tmp_path, env=env)
             for mode in ("flat", "gouraud", "phong", "flat")]
    for p in procs:
        out, err = cli.finish(p)
        assert p.returncode == 0 and out.strip() == "ok", err
    assert dc.load(k)[0].choices[0].mode in ("flat", "gouraud", "phong")
    assert [p.name for p in dc.folder().iterdir()] == [f"{k}.json"]  # no temporary left


def test_render_auto_reads_a_decision_back_and_no_cache_decides_afresh(gl_ctx, monkeypatch):
    scene = scene_with()
    first = ra.render_auto(gl_ctx, scene, SIZE, 0.08, None, False)
    assert first.sidecar["cache"]["hit"] is False and Path(first.sidecar["cache"]["file"]).is_file()
    decide = Session.decide
    calls = []
    monkeypatch.setattr(Session, "decide", lambda self, *a, **k: calls.append(1) or decide(self, *a, **k))
    again = ra.render_auto(gl_ctx, scene_with(), SIZE, 0.08, None, False)
    assert calls == [] and again.sidecar["cache"]["hit"] is True
    assert again.sidecar["objects"] == first.sidecar["objects"]
    assert np.array_equal(again.image, first.image)
    fresh = ra.render_auto(gl_ctx, scene_with(), SIZE, 0.08, None, False, use_cache=False)
    assert calls == [1] and fresh.sidecar["cache"]["hit"] is False
    other = ra.render_auto(gl_ctx, replace(scene_with(), source="x"), SIZE, 0.05, None, False)
    assert calls == [1, 1] and other.sidecar["cache"]["hit"] is False  # another budget
