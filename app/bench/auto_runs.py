"""`bench auto`'s runs of the real command: `shadelab render` in a child process, as a user
runs it, with its CPU seconds (every thread, from the OS's account of the child) and wall
seconds; the scene written as TOML first."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.errors import ShadelabError


@dataclass
class Run:
    """One child `shadelab render`: its CPU and wall seconds and (auto) its sidecar."""

    cpu_s: float
    wall_s: float
    sidecar: dict | None


def toml_text(data: dict) -> str:
    """`data` (tables, arrays of tables, numbers, strings, lists) as TOML."""
    lines = []
    for key, value in data.items():
        items = value if isinstance(value, list) else [value]
        for item in items:
            lines.append(f"[[{key}]]" if isinstance(value, list) else f"[{key}]")
            for k, v in item.items():
                if isinstance(v, dict):
                    inner = ", ".join(f"{a} = {_value(b)}" for a, b in v.items())
                    lines.append(f"{k} = {{ {inner} }}")
                else:
                    lines.append(f"{k} = {_value(v)}")
    return "\n".join(lines) + "\n"


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, int | np.integer):  # an integer key (render.samples) refuses 0.0
        return str(int(v))
    return repr(float(v))


def render(scene: Path, size: tuple[int, int], out: Path, args: list[str], cache: Path) -> Run:
    """`shadelab render SCENE --size WxH --out OUT ARGS` with SHADELAB_CACHE=`cache`; raises
    ShadelabError (with its stderr) if it fails."""
    cmd = [sys.executable, "-m", "app", "render", str(scene), "--size", f"{size[0]}x{size[1]}",
           "--out", str(out), "--force", *args]
    env = {**os.environ, "SHADELAB_CACHE": str(cache)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise ShadelabError(f"bench auto: {' '.join(cmd[2:])} failed: {done.stderr.strip()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    sidecar = out.with_suffix(".json")
    return Run(cpu, wall, json.loads(sidecar.read_text()) if "auto" in args else None)
