"""What an image's draw carries: no diagnostic targets, no occlusion query, unless asked.

The diagnostic variant's targets are compared with analytic geometry here (the
sphere's eye-space surface), not with another output of the renderer.
"""

from dataclasses import replace

import moderngl
import numpy as np
import pytest

from app.adaptive import prepare
from app.render.renderer import Renderer
from app.render.request import COVERAGE, TARGETS, DrawRequest, RenderOptions
from app.scene.contract import MODES
from app.scene.parse import parse_scene
from tests.support import numerics as ns

SIZE = (64, 48)
EYE = np.array([0.0, 0.0, 4.0])


def sphere_scene(two_sided: bool = True):
    return parse_scene({
        "camera": {"eye": EYE.tolist(), "target": [0, 0, 0], "fov_y": 40.0},
        "render": {"size": list(SIZE), "two_sided": two_sided},
        "light": [{"type": "directional", "direction": [0.3, -0.5, -1.0], "ambient": [0.1] * 3,
                   "diffuse": [0.8] * 3, "specular": [0.5] * 3}],
        "object": [{"mesh": "sphere", "segments": 48, "rings": 24}]})


@pytest.fixture
def renderer(gl_ctx):
    r = Renderer(gl_ctx)
    r.load(sphere_scene())
    yield r
    r.release()


def draw_three_targets(renderer, mode: str, diagnostic: bool) -> list[np.ndarray]:
    """Draw into colour + two float attachments cleared to -7; read all three back."""
    ctx = renderer.ctx
    colour = [ctx.renderbuffer(SIZE, 4, dtype="f4") for _ in range(3)]
    depth = ctx.depth_renderbuffer(SIZE)
    fbo = ctx.framebuffer(color_attachments=colour, depth_attachment=depth)
    try:
        fbo.use()
        fbo.clear(-7.0, -7.0, -7.0, -7.0, depth=1.0)
        outputs = {TARGETS} if diagnostic else set()
        renderer.draw(DrawRequest(mode, SIZE, outputs=outputs))
        return [np.frombuffer(fbo.read(components=4, attachment=i, dtype="f4"), np.float32)
                .reshape(SIZE[1], SIZE[0], 4) for i in range(3)]
    finally:
        fbo.release()
        for obj in (*colour, depth):
            obj.release()


def compiled_texts(renderer) -> str:
    """The GLSL of every stage of the last draw's programs, as the driver got it."""
    specs = [key.spec for key in renderer.active_keys]
    return "\n".join(src.text for spec in specs for src in renderer.programs.sources[spec].values())


@pytest.mark.parametrize("mode", MODES)
def test_an_image_program_declares_colour_alone(renderer, mode):
    """GL leaves an attachment the program has no output for undefined, so the
    program's text is what can be checked: no DIAGNOSTIC, so no position/normal output."""
    renderer.render(DrawRequest(mode, SIZE))
    assert renderer.active_keys and not any(key.diagnostic for key in renderer.active_keys)
    assert "#define DIAGNOSTIC" not in compiled_texts(renderer)
    renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}, count_fragments=True))
    assert "#define DIAGNOSTIC 1" in compiled_texts(renderer)


@pytest.mark.parametrize("mode", MODES)
def test_the_diagnostic_variant_writes_the_surface_it_lit(renderer, mode):
    """Position on the unit sphere (within its tessellation), a unit normal facing the eye."""
    colour, position, normal = draw_three_targets(renderer, mode, diagnostic=True)
    covered = colour[..., 3] > 0
    assert covered.mean() > 0.2 and all(key.diagnostic for key in renderer.active_keys)
    assert (position[covered][:, 3] == 1.0).all() and (position[~covered] == -7.0).all()
    p = position[covered][:, :3].astype(np.float64) + EYE  # eye space -> world (view is a shift)
    assert np.abs(np.linalg.norm(p, axis=1) - 1.0).max() < 0.02
    n = normal[covered][:, :3].astype(np.float64)
    assert np.abs(np.linalg.norm(n, axis=1) - 1.0).max() < 0.01  # Gouraud: interpolated
    assert np.mean(np.sum(n * -position[covered][:, :3], axis=1) > 0) > 0.99


def test_render_counts_fragments_only_when_asked(renderer):
    renderer.render(DrawRequest("phong", SIZE, samples=0))
    assert renderer.stats.fragments == 0 and renderer.stats.evaluations == 0
    # single-sampled: a multisampled target's query counts every covered sample
    renderer.render(DrawRequest("phong", SIZE, count_fragments=True, samples=0))
    fragments = renderer.stats.fragments
    # the sphere's disc (radius tan(asin(1/4)) / tan(20 deg) of half the height) passes the
    # depth test once, and some back faces drawn before the front ones over them again
    r = np.tan(np.arcsin(0.25)) / np.tan(np.radians(20.0)) * SIZE[1] / 2
    assert 0.95 * np.pi * r * r < fragments < 2.0 * np.pi * r * r
    assert renderer.stats.evaluations == fragments


def test_the_flat_layout_gives_each_face_its_own_last_vertex_and_keeps_the_winding(renderer):
    from app.render.gpu_mesh import flat_layout

    mesh = renderer.meshes[0]
    vertices, indices = flat_layout(mesh.positions, mesh.faces)
    n_faces = len(mesh.faces)
    assert (indices[:, 2] == np.arange(n_faces)).all()  # face f's provoking vertex is f
    assert len(vertices) <= n_faces + 0.05 * len(mesh.positions)  # ~F vertices, not F + V
    drawn = vertices[indices.astype(np.int64), :3].astype(np.float64)
    exact = mesh.positions[mesh.faces]
    rotated = [np.abs(drawn - np.roll(exact, k, axis=1)).max(axis=(1, 2)) < 1e-6 for k in range(3)]
    assert np.logical_or.reduce(rotated).all()  # a cyclic rotation: the same front face
    # lit where the suite's flat rule says: the face's (or its quad's) centroid and normal
    centroid, unit = ns.flat_faces(mesh.positions, mesh.faces, False, False, mesh.positions)
    np.testing.assert_allclose(vertices[:n_faces, 3:6], centroid, atol=1e-6)
    np.testing.assert_allclose(vertices[:n_faces, 6:9], unit, atol=1e-6)


def test_the_flat_layout_is_built_when_flat_first_draws_and_only_then(renderer):
    gpu = renderer.gpu_meshes[0]
    renderer.render(DrawRequest("phong", SIZE))
    renderer.render(DrawRequest("gouraud", SIZE))
    assert gpu.flat_nbytes == 0 and gpu.nbytes > 0
    writes = gpu.buffer_writes
    renderer.render(DrawRequest("flat", SIZE))
    built = gpu.flat_nbytes
    assert built > 0 and gpu.buffer_writes == writes + 2
    renderer.render(DrawRequest("flat", SIZE))
    assert gpu.flat_nbytes == built and gpu.buffer_writes == writes + 2  # once
    # about F vertices of 36 B and F index triples of 12 B
    assert abs(built - 48 * gpu.face_count) < 0.05 * 48 * gpu.face_count


def test_a_degenerate_face_gets_a_zero_normal_not_nan():
    from app.render.gpu_mesh import flat_layout

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], float)
    vertices, _ = flat_layout(positions, np.array([[0, 1, 2], [0, 1, 3], [0, 0, 0]]))
    assert np.isfinite(vertices).all()
    np.testing.assert_array_equal(vertices[0, 6:9], [0, 0, 1])
    np.testing.assert_array_equal(vertices[1, 6:9], [0, 0, 0])  # collinear corners
    np.testing.assert_array_equal(vertices[2, 6:9], [0, 0, 0])  # one vertex thrice


def test_flat_draws_its_own_vertex_colour_whatever_convention_was_left_set(renderer):
    """The flat layout relies on the last vertex being the provoking one: draw sets it."""
    reference = renderer.render(DrawRequest("flat", SIZE)).color
    renderer.ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION
    try:
        assert (renderer.render(DrawRequest("flat", SIZE)).color == reference).all()
    finally:
        renderer.ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION


def test_an_unknown_flat_path_is_refused_at_construction(gl_ctx):
    with pytest.raises(ValueError, match="unknown flat path 'compute'"):
        Renderer(gl_ctx, options=RenderOptions(flat_path="compute"))


@pytest.mark.parametrize(("shape", "params"), [
    ("torus", {}), ("cube", {}), ("icosphere", {"subdivisions": 4}),
    ("sphere", {"segments": 200, "rings": 100})])
def test_the_flat_layout_is_valid_on_other_meshes(shape, params):
    """Against the mesh itself (float64 corners): the provoking vertex is the face's own and
    carries its lighting point and unit normal (the suite's flat rule: its own, or its
    quad's), the corners are a rotation of the face's (the same winding), and nearly every
    vertex is some face's own."""
    from app.geometry.shapes import make_shape
    from app.render.gpu_mesh import flat_layout

    mesh = make_shape(shape, params)
    vertices, indices = flat_layout(mesh.positions, mesh.faces)
    n_faces = len(mesh.faces)
    assert (indices[:, 2] == np.arange(n_faces)).all()
    # each vertex is a face's own or a shared position: ~max(F, V), not F + V
    assert len(vertices) <= max(n_faces, len(mesh.positions)) + 0.05 * len(mesh.positions)
    drawn = vertices[indices.astype(np.int64), :3].astype(np.float64)
    exact = mesh.positions[mesh.faces]
    rotated = [np.abs(drawn - np.roll(exact, k, axis=1)).max(axis=(1, 2)) < 1e-6 for k in range(3)]
    assert np.logical_or.reduce(rotated).all()
    centroid, unit = ns.flat_faces(mesh.positions, mesh.faces, False, False, mesh.positions)
    np.testing.assert_allclose(vertices[:n_faces, 3:6], centroid, atol=1e-6)
    np.testing.assert_allclose(vertices[:n_faces, 6:9], unit, atol=1e-6)
    if shape in ("cube", "sphere", "torus"):  # their quads are lit as one face
        assert (ns.quad_partners(mesh.positions, mesh.faces) >= 0).sum() >= n_faces // 2


# ------------------------------------------------------------ work spread over units


def two_objects_scene():
    """A sphere in front of a torus: parts of each object's faces overlap in depth."""
    return parse_scene({
        "camera": {"eye": EYE.tolist(), "target": [0, 0, 0], "fov_y": 40.0},
        "render": {"size": list(SIZE)},
        "light": [{"type": "point", "position": [2.0, 2.0, 3.0], "diffuse": [0.8] * 3,
                   "specular": [0.6] * 3}],
        "object": [{"mesh": "sphere", "segments": 40, "rings": 20, "translate": [0.3, 0, 0.5],
                    "material": {"shininess": 80.0}},
                   {"mesh": "torus", "scale": [1.4] * 3, "rotate": [60.0, 0, 0]}]})


def covered(mode: str, part: tuple[int, int] = (0, 1)) -> DrawRequest:
    """A render of `mode` at SIZE that reads coverage back (one 8-bit readback)."""
    return DrawRequest(mode, SIZE, outputs={COVERAGE}, part=part)


@pytest.mark.parametrize("flat_path", ["vertex", "geometry"])
@pytest.mark.parametrize("n", [2, 7])
def test_a_frame_drawn_in_parts_is_the_whole_frame(gl_ctx, flat_path, n):
    """n draws of `part` (k, n) into one framebuffer, cleared once, give the pixels of one
    whole draw exactly, in every mode (the viewer times and probes heavy frames so)."""
    r = Renderer(gl_ctx, options=RenderOptions(flat_path=flat_path))
    try:
        r.load(two_objects_scene())
        for mode in MODES:
            whole = r.render(covered(mode))
            done = [r.render(covered(mode, part=(k, n))) for k in range(n)]
            assert done[:-1] == [None] * (n - 1)
            assert whole.coverage.sum() > SIZE[0] * SIZE[1] // 4
            assert np.array_equal(done[-1].color, whole.color)
            assert np.array_equal(done[-1].coverage, whole.coverage)
            first = r.render(covered(mode, part=(0, n)))  # then only the first part: less
            assert first is None
            partial = r._target.read_rgba()[..., 3] > 0
            assert partial.sum() < whole.coverage.sum()
    finally:
        r.release()


def test_a_part_must_be_one_of_n():
    for part in [(1, 1), (-1, 2), (0, 0)]:
        with pytest.raises(ValueError, match="part"):
            DrawRequest("phong", SIZE, part=part)
    with pytest.raises(ValueError, match="targets is drawn whole"):
        DrawRequest("flat", SIZE, outputs={TARGETS}, part=(0, 2))


@pytest.mark.parametrize("mode", MODES)
def test_coverage_is_the_targets_coverage_and_colour(renderer, mode):
    """One 8-bit readback (coverage from alpha) gives what the float targets give: the
    coverage the sphere's analytic silhouette bounds, and the same colour."""
    shot = renderer.render(covered(mode))
    color, covered_px = shot.color, shot.coverage
    targets = renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}))
    assert np.array_equal(covered_px, targets.covered)
    assert np.abs(color.astype(int) - targets.color.astype(int)).max() <= 1
    # the unit sphere at distance 4, fov_y 40: its silhouette radius in pixels
    radius = SIZE[1] / 2 / np.tan(np.radians(20.0)) * np.tan(np.arcsin(1 / 4))
    ys, xs = np.nonzero(covered_px)
    r = np.hypot(xs + 0.5 - SIZE[0] / 2, ys + 0.5 - SIZE[1] / 2)
    assert r.max() <= radius + 1.0 and covered_px.sum() >= 0.9 * np.pi * (radius - 1) ** 2


def test_compile_and_upload_prepare_a_draw_without_drawing(gl_ctx):
    """A viewer pays a first draw's costs in units of their own (app/adaptive/prepare.py):
    compile (the programs), upload (the buffers, the flat layout built), warm-up (one face,
    1 x 1)."""
    r = Renderer(gl_ctx, options=RenderOptions(flat_path="vertex"))
    try:
        r.load(two_objects_scene())
        request = DrawRequest("flat", (640, 480))
        assert not prepare.compiled(r, request)
        prepare.compile_programs(r, request)
        assert prepare.compiled(r, request) and all(g.flat_nbytes == 0 for g in r.gpu_meshes)
        prepare.upload(r, request)
        assert all(g.flat_nbytes > 0 for g in r.gpu_meshes)
        prepare.warm_up(r, request)
        assert r._target is None  # it drew no frame-sized target
    finally:
        r.release()


def test_a_renderer_that_borrows_meshes_draws_them_and_leaves_them(gl_ctx):
    """The viewer's auto draws its choice with the session's built levels (`borrow`):
    the same image as building them, nothing built, and releasing it frees nothing."""
    scene = two_objects_scene()
    lender, borrower, own = Renderer(gl_ctx), Renderer(gl_ctx), Renderer(gl_ctx)
    try:
        lender.load(scene)
        own.load(scene)
        lender.render(covered("flat"))  # buffers and the flat layout built
        borrower.load(scene, borrow=lender.gpu_meshes)
        assert borrower.gpu_meshes[0] is lender.gpu_meshes[0]
        writes = [g.buffer_writes for g in lender.gpu_meshes]
        got = borrower.render(covered("flat"))
        assert [g.buffer_writes for g in lender.gpu_meshes] == writes
        want = own.render(covered("flat"))
        assert np.array_equal(got.color, want.color) and np.array_equal(got.coverage, want.coverage)
        borrower.release()
        again = lender.render(covered("flat"))
        assert np.array_equal(again.color, want.color)
        wrong = Renderer(gl_ctx)
        try:
            with pytest.raises(ValueError, match="borrow 2 meshes for 1"):
                wrong.load(replace(scene, objects=scene.objects[:1]), borrow=lender.gpu_meshes)
        finally:
            wrong.release()
    finally:
        for r in (lender, borrower, own):
            r.release()
