"""The live view's payload (app/lecture/live.py) without a browser: the renderer's own meshes
and programs as GLSL ES, one program per distinct spec, the switch's program, the shared wipe
reference of a view's tessellation variants, and the page's canvas attributes."""

import base64

import numpy as np

from app.lecture.fig_flat import tessellation_live
from app.lecture.fig_transform import normal_matrix_live
from app.lecture.live import analytic_key, live_payload
from app.lecture.page import live_html
from app.lecture.registry import figure
from app.render.renderer import Renderer
from app.scene.parse import load_scene

SIZE = (64, 48)


def test_tessellation_variants_share_a_ray_cast_and_a_moved_sphere_does_not():
    scene = load_scene(figure(5).scene_path())
    spec = tessellation_live(scene)
    assert len({analytic_key(v.scene) for v in spec.variants}) == 1
    assert spec.variants[spec.default].scene.objects[0].params == scene.objects[0].params
    moved = load_scene(figure(5).scene_path())
    moved.objects[0].translate = moved.objects[0].translate + 1e-12
    assert analytic_key(moved) != analytic_key(scene)


def test_the_payload_holds_the_renderers_meshes_and_programs_as_glsl_es(gl_ctx):
    scene = load_scene(figure(15).scene_path())
    r = Renderer(gl_ctx)
    calls = []

    def reference(renderer, s, size):
        from app.lecture.live import reference_image
        calls.append(size)
        return reference_image(renderer, s, size)

    try:
        payload = live_payload(r, normal_matrix_live(scene), SIZE, "15", reference)
        mesh = r.meshes[0]
    finally:
        r.release()
    (variant,) = payload["variants"]
    obj = variant["objects"][0]
    positions = np.frombuffer(base64.b64decode(obj["positions"]), "<f4").reshape(-1, 3)
    indices = np.frombuffer(base64.b64decode(obj["indices"]), "<u4" if obj["wide"] else "<u2")
    assert np.array_equal(positions, mesh.positions.astype("<f4"))
    assert np.array_equal(indices.reshape(-1, 3), mesh.faces)
    programs = payload["programs"]
    assert set(obj["programs"]) == {"flat", "gouraud", "phong", "wrong"}
    assert len(programs) == 4  # one per distinct program
    assert all(p["vs"].startswith("#version 300 es") and p["fs"].startswith("#version 300 es")
               for p in programs)
    assert "mat3(u_model_view) * object_normal()" in programs[obj["programs"]["wrong"]]["vs"]
    assert "u_normal_matrix * object_normal()" in programs[obj["programs"]["phong"]]["vs"]
    assert calls == [SIZE] and variant["reference"].startswith("data:image/png;base64,")
    html = live_html(payload)
    assert 'data-figure="15"' in html and 'name="wrong"' in html and 'name="wipe"' in html
    assert f'width="{SIZE[0]}" height="{SIZE[1]}"' in html
