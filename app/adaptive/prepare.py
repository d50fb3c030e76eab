"""A first draw's costs, paid ahead in stages: compile, upload, warm up.

On llvmpipe a draw in a mode the renderer has not drawn yet pays for compiling its
programs (the GLSL compile), creating its buffers (the flat layout is about 25 ms at
65k faces) and the driver's own compile of the program's variants at its first draw
(10-40 ms). A caller spreading work over frames (the viewer's adaptive quality) pays
each as a unit of its own, apart from any frame it times. These build on the renderer's
public `keys(request)`; nothing here draws more than one face.
"""

from __future__ import annotations

import moderngl

from app.render.renderer import Renderer
from app.render.request import DrawRequest


def compiled(renderer: Renderer, request: DrawRequest) -> bool:
    """Whether every program a draw of `request` uses is compiled already."""
    return all(renderer.programs.has(key.spec) for key in renderer.keys(request))


def compile_programs(renderer: Renderer, request: DrawRequest) -> None:
    """Compile (the first time their keys are seen) the programs `request` would use."""
    for key in renderer.keys(request):
        renderer.programs.get(key.spec)


def upload(renderer: Renderer, request: DrawRequest) -> None:
    """Create every buffer a draw of `request` reads, drawing nothing (compiling its
    programs if new: the layout a program reads comes from its key)."""
    compile_programs(renderer, request)
    for gpu, key in zip(renderer.gpu_meshes, renderer.keys(request), strict=True):
        gpu.upload_for(key.layout)


def warm_up(renderer: Renderer, request: DrawRequest) -> None:
    """Draw one face of each object at `request`'s size and camera into a 1 x 1 framebuffer:
    the driver compiles the programs' variants then, at the cost of one face."""
    faces = max(1, max(g.face_count for g in renderer.gpu_meshes))
    ctx = renderer.ctx
    color, depth = ctx.renderbuffer((1, 1), 4), ctx.depth_renderbuffer((1, 1))
    fbo = ctx.framebuffer([color], depth)
    try:
        fbo.use()
        fbo.clear(depth=1.0)
        renderer.draw(DrawRequest(request.modes, request.size, request.camera, part=(0, faces)))
        ctx.finish()
    finally:
        for obj in (fbo, color, depth):
            obj.release()
        _unbind(ctx)


def _unbind(ctx: moderngl.Context) -> None:
    """Leave the context's default framebuffer bound, not the released one."""
    if ctx.screen is not None:
        ctx.screen.use()
