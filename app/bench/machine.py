"""What a result was measured on: GL renderer, CPU, versions, command."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

import moderngl

from app.platforms.info import cpu_model, gl_info

_PACKAGES = ("shadelab", "numpy", "moderngl", "glcontext", "trimesh", "flip-evaluator",
             "matplotlib", "scipy", "pyrender", "pyvista", "vtk")


def versions() -> dict[str, str]:
    """Installed versions of the packages a result depends on (absent ones left out)."""
    found = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return found


def git_commit() -> str | None:
    """The checkout's commit, if this runs from one."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             timeout=5, cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.TimeoutExpired):
        return None
    commit = out.stdout.strip() if out.returncode == 0 else ""
    return commit or None


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages: how busy the shared machine was."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def machine_info(ctx: moderngl.Context | None, backend: str | None, argv: list[str]) -> dict:
    """Everything a reader needs to judge where the numbers came from."""
    info = {
        "load_average_start": load_average(),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": "shadelab bench " + " ".join(argv),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python_executable": sys.executable,
        "versions": versions(),
        "commit": git_commit(),
    }
    if ctx is not None:
        info["backend"] = backend
        info["gl"] = gl_info(ctx)
    return info


def cell_columns(info: dict) -> dict[str, str]:
    """What every cell row carries of the machine, so a CSV row alone says where it was measured."""
    gl = info.get("gl", {})
    return {"gl_renderer": gl.get("GL_RENDERER", ""), "gl_version": gl.get("GL_VERSION", ""),
            "cpu": f"{info['cpu']} ({info['cpu_count']} cores)",
            "versions": ", ".join(f"{k} {v}" for k, v in info["versions"].items())}


# What a report says of its sampling, where all its renders are measurements (the matrix,
# variants, overdraw and auto benches: their scenes and timing framebuffers are single-sampled).
SINGLE_SAMPLED = ("Sampling: every frame time and error here is single-sampled (one sample per "
                  "pixel, render.samples = 0: the exact path measurements use); `render` and "
                  "`view` draw their pictures 4x multisampled.")


def machine_lines(info: dict) -> list[str]:
    """The machine as a few Markdown lines."""
    gl = info.get("gl", {})
    lines = [f"- command: `{info['command']}`",
             f"- CPU: {info['cpu']} ({info['cpu_count']} cores), {info['platform']}"]
    if gl:
        lines.append(f"- OpenGL: {gl['GL_RENDERER']}, {gl['GL_VERSION']} ({info['backend']})")
    lines.append("- versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()))
    lines.append(f"- date: {info['date']}" + (f", commit {info['commit']}" if info.get("commit") else ""))
    if info.get("load_average_start"):
        end = info.get("load_average_end")
        lines.append(f"- load average (1/5/15 min) at start {info['load_average_start']}"
                     + (f", at end {end}" if end else ""))
    return lines
