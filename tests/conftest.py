"""Shared fixtures. GL contexts for tests are created here and in tests/test_headless.py only."""

from collections.abc import Iterator
from pathlib import Path

import moderngl
import pytest

from app.platforms.headless import HeadlessContext, create_context
from app.render.renderer import Renderer


@pytest.fixture(scope="session")
def gl_headless() -> Iterator[HeadlessContext]:
    """The session's EGL context, wrapped; most tests want `gl_ctx` instead."""
    hc = create_context("egl")
    yield hc
    hc.release()


@pytest.fixture(scope="session")
def gl_ctx(gl_headless: HeadlessContext) -> moderngl.Context:
    """A moderngl context (EGL, core 3.3+, no screen: render into FBOs) shared by the session.

    Pixel (0, 0) of anything read back from it is GL's bottom-left.
    """
    return gl_headless.ctx


@pytest.fixture(autouse=True)
def _gl_ctx_per_test(request: pytest.FixtureRequest) -> Iterator[None]:
    """For tests that use `gl_ctx`: make it current first, delete their dropped GL objects after.

    The session context uses gc_mode "context_gc" (see app/platforms/headless.py), so a
    GL object a test drops is only queued; deleting the queue after each test
    keeps GL memory flat over the session. Making it current guards against a
    test that left another context current.
    """
    if not {"gl_ctx", "gl_headless"} & set(request.fixturenames):
        yield
        return
    hc: HeadlessContext = request.getfixturevalue("gl_headless")
    hc.make_current()
    yield
    hc.gc()


def _shared_mesh_candidates() -> list[Path]:
    """Where shared/meshes may be: $SHADELAB_SHARED_MESHES, beside the repository, or
    beside the repository a local clone was made from (`git clone . /tmp/x`)."""
    import os
    import subprocess

    repo = Path(__file__).resolve().parents[1]
    found = [Path(os.environ["SHADELAB_SHARED_MESHES"])] if "SHADELAB_SHARED_MESHES" in os.environ else []
    found.append(repo.parent / "shared" / "meshes")
    origin = subprocess.run(["git", "-C", str(repo), "config", "--get", "remote.origin.url"],
                            capture_output=True, text=True).stdout.strip()
    if origin and Path(origin).is_dir():
        found.append(Path(origin).resolve().parent / "shared" / "meshes")
    return found


@pytest.fixture(scope="session")
def mesh_dir() -> Path:
    """The real public meshes of shared/meshes (CI has them beside the repository)."""
    candidates = _shared_mesh_candidates()
    for path in candidates:
        if path.is_dir():
            return path
    pytest.fail(f"test meshes not found at {', '.join(map(str, candidates))} "
                "(CI puts shared/ beside the repo; or set SHADELAB_SHARED_MESHES)")


@pytest.fixture(scope="module")
def renderer(gl_ctx: moderngl.Context) -> Iterator[Renderer]:
    """A Renderer on the session context, shared by a module (modules may define their own)."""
    r = Renderer(gl_ctx)
    yield r
    r.release()


@pytest.fixture(scope="module")
def glsl(gl_ctx: moderngl.Context):
    """lighting.glsl's own functions on exact float32 inputs (tests/numerics_support.py)."""
    import numerics_support

    eq = numerics_support.GlslEquation(gl_ctx)
    yield eq
    eq.release()
