"""`bench peers`' baselines: a minimal hand-written moderngl Blinn-Phong shader, and the floor.

The hand-written program is what a student would write for the same model and
the bench's scene (one point light with attenuation, one spot light with the
X3D linear ramp, two-sided, Blinn-Phong): GLSL's normalize and pow, none of
shadelab's guards, its eye-space lights and matrices uploaded once. The floor
draws the same mesh in a constant colour: what any renderer pays to transform,
rasterise, clear and read back, before lighting. Both read back as
`Renderer.render()` does (RGB8 into a flipped numpy array).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

_VERTEX = """#version 330 core
uniform mat4 u_mvp;
uniform mat4 u_model_view;
uniform mat3 u_normal_matrix;
in vec3 in_position;
in vec3 in_normal;
out vec3 v_position;
out vec3 v_normal;
void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    v_normal = u_normal_matrix * in_normal;
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
"""

_BLINN_PHONG = """#version 330 core
struct Light { vec3 position, direction, ambient, diffuse, specular, attenuation;
               float cutoff, beam_width; };
uniform Light u_lights[2];  // 0: point, 1: spot
uniform vec3 u_ka, u_kd, u_ks;
uniform float u_shininess;
in vec3 v_position;
in vec3 v_normal;
out vec4 f_color;
void main() {
    vec3 N = normalize(v_normal);
    if (!gl_FrontFacing) N = -N;
    vec3 V = normalize(-v_position);
    vec3 colour = vec3(0.0);
    for (int i = 0; i < 2; ++i) {
        Light l = u_lights[i];
        vec3 to_light = l.position - v_position;
        float d = length(to_light);
        vec3 L = to_light / d;
        float f = 1.0 / max(l.attenuation.x + l.attenuation.y * d + l.attenuation.z * d * d, 1.0);
        if (i == 1) {
            float alpha = acos(dot(-L, l.direction));
            f *= clamp((l.cutoff - alpha) / max(l.cutoff - l.beam_width, 1e-6), 0.0, 1.0);
        }
        vec3 H = normalize(L + V);
        float n_dot_l = dot(N, L);
        float s = n_dot_l > 0.0 ? pow(max(dot(N, H), 0.0), u_shininess) : 0.0;
        colour += f * (l.ambient * u_ka + l.diffuse * u_kd * max(n_dot_l, 0.0) + l.specular * u_ks * s);
    }
    f_color = vec4(clamp(colour, 0.0, 1.0), 1.0);
}
"""

_FLOOR = """#version 330 core
out vec4 f_color;
void main() { f_color = vec4(0.8, 0.5, 0.3, 1.0); }
"""

KINDS = ("handwritten", "floor")


@contextmanager
def baseline(kind: str, rings: int, size) -> Iterator[tuple[Callable[[], np.ndarray], dict]]:
    """A frame function (clear, draw, read back) and its info, for `kind` in KINDS."""
    from app.bench.matrix import bench_scene
    from app.platforms.headless import create_context
    from app.platforms.info import gl_info
    from app.render.attributes import floats, vertex_array
    from app.scene.frame import prepare_frame
    from app.scene.object_mesh import object_mesh

    scene = bench_scene(rings, 64.0)
    mesh = object_mesh(scene.objects[0], scene.source, "object[0].mesh")
    frame = prepare_frame(scene, scene.camera, size[0] / size[1])
    with create_context("egl") as headless:
        ctx = headless.ctx
        program = ctx.program(vertex_shader=_VERTEX,
                              fragment_shader=_BLINN_PHONG if kind == "handwritten" else _FLOOR)
        _upload(program, frame, scene)
        data = np.hstack([mesh.positions, mesh.normals]).astype("f4")
        vbo = ctx.buffer(data.tobytes())
        ibo = ctx.buffer(mesh.faces.astype("u4").tobytes())
        vao = vertex_array(ctx, program, vbo, floats("in_position", "in_normal"), ibo)
        color, depth = ctx.renderbuffer(size, 4), ctx.depth_renderbuffer(size)
        fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        background = [float(c) for c in scene.render.background]
        w, h = size

        def draw() -> np.ndarray:
            fbo.use()
            ctx.enable(ctx.DEPTH_TEST)
            fbo.clear(*background, 0.0, depth=1.0)
            vao.render()
            data = fbo.read(components=3, alignment=1)
            return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()

        try:
            label = "hand-written Blinn-Phong" if kind == "handwritten" else "constant colour (floor)"
            yield draw, {"renderer": f"{label} ({gl_info(ctx)['GL_RENDERER']})", "aa": "off"}
        finally:
            for obj in (vao, vbo, ibo, fbo, color, depth, program):
                obj.release()


def _upload(program, frame, scene) -> None:
    """The frame's matrices and eye-space lights, and the material, once."""
    from app.render.uniforms import set_values

    of = frame.objects[0]
    values = {"u_mvp": of.mvp, "u_model_view": of.model_view, "u_normal_matrix": of.normal_matrix}
    m = scene.objects[0].material
    values.update(u_ka=np.asarray(m.ambient), u_kd=np.asarray(m.diffuse), u_ks=np.asarray(m.specular),
                  u_shininess=float(m.shininess))
    for i, light in enumerate(frame.lights):  # the bench scene: the point light, then the spot
        for name in ("position", "direction", "ambient", "diffuse", "specular", "attenuation",
                     "cutoff", "beam_width"):
            value = getattr(light, name)
            values[f"u_lights[{i}].{name}"] = float(value) if np.ndim(value) == 0 else np.asarray(value)
    set_values(program, values)
