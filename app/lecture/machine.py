"""The machine a gallery was measured on: GL renderer and CPU, named on the page."""

import os

import moderngl

from app.platforms.info import cpu_model, gl_info


def machine(ctx: moderngl.Context) -> dict[str, str]:
    """GL renderer, GL version and CPU (with its count of logical CPUs)."""
    info = gl_info(ctx)
    return {"gl_renderer": info["GL_RENDERER"], "gl_version": info["GL_VERSION"],
            "cpu": f"{cpu_model()} ({os.cpu_count()} logical CPUs)"}
