"""The decision cache: a decision made once is read back for the same inputs.

The key is the SHA-256 of everything that decides: the scene's content (lights,
camera, render settings, each object with its mesh file's SHA-256 in place of its
path), the image size, the budgets, the cost model's coefficients, the GL renderer
and version strings, the shaders' sources, the package version and this module's
FORMAT. An entry is a JSON file `decisions/<key>.json` in the cache folder
($SHADELAB_CACHE, else $XDG_CACHE_HOME/shadelab, else ~/.cache/shadelab), written
atomically (app/outputs.py): concurrent writers of one key each write a whole file,
and the last rename wins. An entry that does not read back as a decision of its key
(truncated, edited, another format, not a file) is a miss, and the fresh decision
replaces it. The folder holds at most MAX_ENTRIES entries: the least recently used go.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from app import __version__
from app.adaptive.decimate import cache_dir, content_hash
from app.adaptive.decision import Decision
from app.errors import ShadelabError
from app.outputs import write_atomic
from app.resources import shader_dir
from app.scene.contract import Scene

FORMAT = 1           # bumped whenever what a decision means changes
MAX_ENTRIES = 512    # each is a few KB
FOLDER = "decisions"


def folder() -> Path:
    return cache_dir() / FOLDER


def decision_key(scene: Scene, size: tuple[int, int], budget: dict, model_id: str,
                 gl: dict[str, str]) -> str:
    """The cache key of deciding `scene` at `size` for `budget` (a Decision's budget dict)
    with the cost model `model_id` on the GL context described by `gl`."""
    inputs = {"format": FORMAT, "version": __version__, "scene": _scene_content(scene),
              "size": [int(v) for v in size], "budget": budget, "model": model_id,
              "gl": {k: gl.get(k, "") for k in ("GL_RENDERER", "GL_VERSION")},
              "shaders": _shaders_hash()}
    text = json.dumps(inputs, sort_keys=True, default=_plain, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _scene_content(scene: Scene) -> dict:
    """What of `scene` a decision depends on, with files named by their content."""
    objects = []
    for obj in scene.objects:
        d = asdict(obj)
        d.pop("base_dir")
        path = obj.mesh_path()
        if path is not None:
            d["mesh"] = "sha256:" + content_hash(path)
        objects.append(d)
    return {"objects": objects, "lights": [asdict(x) for x in scene.lights],
            "camera": None if scene.camera is None else asdict(scene.camera),
            "render": asdict(scene.render)}


def _plain(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot key {type(value).__name__}")


def _shaders_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(shader_dir().rglob("*")):
        if path.is_file():
            digest.update(str(path.relative_to(shader_dir())).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def entry(key: str) -> Path:
    return folder() / f"{key}.json"


def load(key: str) -> tuple[Decision, dict] | None:
    """The cached decision of `key` and what was stored beside it, or None (a miss: absent,
    or not readable as an entry of this key)."""
    path = entry(key)
    try:
        data = json.loads(path.read_bytes())
        if data.get("format") != FORMAT or data.get("key") != key:
            return None
        decision = Decision.from_dict(data["decision"])
        extra = data.get("extra", {})
        if not isinstance(extra, dict):
            return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: the last to be evicted
    return decision, extra


def store(key: str, decision: Decision, extra: dict | None = None) -> Path | None:
    """Keep `decision` (and `extra`, JSON data) under `key`, replacing what is there; then
    evict the least recently used beyond MAX_ENTRIES. Returns the file, or None where the
    cache folder cannot be written (the decision is still good: it is not kept)."""
    doc = {"format": FORMAT, "key": key, "decision": decision.as_dict(), "extra": extra or {}}
    text = json.dumps(doc, indent=1, allow_nan=False, default=float) + "\n"
    path = entry(key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():  # in the way of the entry: not ours to remove, so not cached
            return None
        write_atomic(path, lambda f: f.write(text.encode()), overwrite=True)
    except (OSError, ShadelabError):
        return None
    evict()
    return path


def evict(keep: int | None = None) -> int:
    """Remove the least recently used entries beyond `keep` (None: MAX_ENTRIES); how many went."""
    keep = MAX_ENTRIES if keep is None else keep
    entries = []
    try:
        names = [p for p in folder().iterdir() if p.suffix == ".json" and not p.name.startswith(".")]
    except OSError:
        return 0
    for p in names:  # a writer's temporary (.shadelab-*) is not an entry
        with contextlib.suppress(OSError):
            if p.is_file():
                entries.append((p.stat().st_mtime, p))
    entries.sort(reverse=True)
    gone = 0
    for _, path in entries[keep:]:
        with contextlib.suppress(OSError):
            path.unlink()
            gone += 1
    return gone
