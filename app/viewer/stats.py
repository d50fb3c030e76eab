"""The window title and the debug counters (F12, soak tests)."""

from pathlib import Path

from app.render.renderer import Renderer
from app.viewer.glstate import GLRegistry, ProcLoader, probe_gl_objects, rss_bytes
from app.viewer.state import ViewState, ViewStatus


def window_title(source: Path, state: ViewState) -> str:
    view = {"split": " (split)", "difference": " (difference)"}.get(state.view, "")
    return f"shadelab - {source.name} - {state.mode}{view}"


def debug_stats(state: ViewState, status: ViewStatus, size: tuple[int, int], renderer: Renderer,
                registry: GLRegistry, loader: ProcLoader | None) -> dict:
    """Counters for soak tests: GL objects (driver and own), programs, memory."""
    gl = probe_gl_objects(loader)
    return {
        "frames": status.frames, "mode": state.mode, "view": state.view,
        "size": list(size), "compile_count": renderer.programs.compile_count,
        "programs": len(renderer.programs.programs),
        "registry": len(registry), "registry_kinds": registry.counts(),
        "gl": gl, "gl_total": sum(gl.values()), "rss_bytes": rss_bytes(),
    }
