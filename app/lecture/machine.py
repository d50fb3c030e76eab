"""The machine a gallery was measured on: GL renderer and CPU, named on the page."""

from pathlib import Path

import moderngl

from app.errors import ShadelabError
from app.files import MIB, read_input
from app.platforms.headless import gl_info

CPUINFO = Path("/proc/cpuinfo")


def cpu_model() -> str:
    """The CPU's model name and how many logical CPUs it has, from /proc/cpuinfo."""
    try:
        text = read_input(CPUINFO, MIB, "cpuinfo").decode("utf-8", "replace")
    except ShadelabError:
        return "unknown CPU"
    names = [line.split(":", 1)[1].strip() for line in text.splitlines()
             if line.lower().startswith("model name") and ":" in line]
    return f"{names[0]} ({len(names)} logical CPUs)" if names else "unknown CPU"


def machine(ctx: moderngl.Context) -> dict[str, str]:
    """GL renderer, GL version and CPU."""
    info = gl_info(ctx)
    return {"gl_renderer": info["GL_RENDERER"], "gl_version": info["GL_VERSION"], "cpu": cpu_model()}
