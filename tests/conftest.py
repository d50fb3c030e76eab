"""Shared fixtures (helpers live in tests/support/). GL contexts for tests are created here and in
tests/platforms/test_headless.py only."""

import signal
from collections.abc import Iterator
from pathlib import Path

import moderngl
import pytest

from app.platforms.headless import HeadlessContext, create_context
from app.render.renderer import Renderer
from tests.support.meshes import MESH_DIR
from tests.support.numerics import GlslEquation

# A suite started in the background by a non-interactive shell (`bash .ci/run &`, nohup)
# inherits SIGINT ignored, and so would every command it runs: the Ctrl-C tests would see
# an ignored signal. A handler here is reset to the default in each child at exec, as a
# terminal starts them.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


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


@pytest.fixture(scope="session")
def mesh_dir() -> Path:
    """The real public meshes, committed in assets/meshes (SOURCES.md there)."""
    return MESH_DIR


@pytest.fixture(scope="module")
def renderer(gl_ctx: moderngl.Context) -> Iterator[Renderer]:
    """A Renderer on the session context, shared by a module (modules may define their own)."""
    r = Renderer(gl_ctx)
    yield r
    r.release()


@pytest.fixture(scope="module")
def glsl(gl_ctx: moderngl.Context):
    """lighting.glsl's own functions on exact float32 inputs (tests/support/numerics.py)."""
    eq = GlslEquation(gl_ctx)
    yield eq
    eq.release()
