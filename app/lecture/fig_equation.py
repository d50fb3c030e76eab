"""Figures 1-3: the lighting equation's parts — the four factors, attenuation, the spotlight."""

import copy

import numpy as np

from app.lecture.gallery import Gallery
from app.lecture.live import LiveSpec, Variant
from app.lecture.plots import Series, line_plot
from app.lecture.result import Panel, Result
from app.scene.contract import Material, Scene

FACTORS = ("ambient", "diffuse", "specular", "emission")


def only(material: Material, factor: str) -> Material:
    """`material` with every factor but one set to zero."""
    zero = np.zeros(3)
    m = Material(ambient=zero, diffuse=zero, specular=zero, emission=zero,
                 shininess=material.shininess)
    setattr(m, factor, getattr(material, factor))
    return m


def four_factors(g: Gallery, scene: Scene) -> Result:
    obj = scene.objects[0]
    full = obj.material
    panels, parts = [], []
    for factor in FACTORS:
        obj.material = only(full, factor)
        image = g.render(scene, "phong")
        parts.append(image.astype(np.int32))
        panels.append(Panel(factor, f"{factor} only", image))
    obj.material = full
    total = g.render(scene, "phong")
    panels.append(Panel("sum", "all four (the renderer's sum)", total))
    summed = np.clip(sum(parts), 0, 255)
    diff = np.abs(total.astype(np.int32) - summed).max(axis=-1)
    r = Result(panels, "Final light = ambient + diffuse + specular + emission: one sphere lit by "
               "each factor alone, and by the full equation. The sum image equals the per-pixel "
               "clamped sum of the four, up to the 8-bit rounding of each part.")
    r.reference = "the per-pixel sum of the four one-factor images, clamped to 255"
    r.measures = "the difference between the full equation's image and that sum, in 8-bit levels"
    worst = int(diff.max())
    r.add("largest |sum − clamped sum of the four|", f"{worst} level{'' if worst == 1 else 's'}",
          "max_diff", worst)
    r.add("pixels within 1 level", f"{(diff <= 1).mean() * 100:.2f} %", "within_1",
          float((diff <= 1).mean()))
    return r


def centre_row_world(g: Gallery, scene: Scene, mode: str = "phong"):
    """The image, and the world-space hit points and coverage along its middle row."""
    t = g.targets(scene, mode)
    row = t.position.shape[0] // 2
    p = t.position[row, :, :3].astype(np.float64)
    view = g.renderer.frame(None, g.size[0] / g.size[1]).view
    world = (np.c_[p, np.ones(len(p))] @ np.linalg.inv(view).T)[:, :3]
    return t, world, t.covered[row]


def _lights_one_at_a_time(scene: Scene):
    """Each of the scene's lights alone (the file enables the first; the others are variants)."""
    lights = scene.lights
    for i, light in enumerate(lights):
        s = copy.copy(scene)
        lone = copy.copy(light)
        lone.enabled = True
        s.lights = [lone]
        yield i, s, lone


def f_att(c: np.ndarray, d: np.ndarray, clamp: bool = True) -> np.ndarray:
    """The slide's min(1 / (c1 + c2·d + c3·d²), 1), or without the min (`clamp=False`)."""
    q = 1.0 / (c[0] + c[1] * d + c[2] * d * d)
    return np.minimum(q, 1.0) if clamp else q


def attenuation(g: Gallery, scene: Scene) -> Result:
    panels, series = [], []
    r = Result([], "")
    worst = 0.0
    for i, s, light in _lights_one_at_a_time(scene):
        c = light.attenuation
        t, world, covered = centre_row_world(g, s)
        red = t.color[t.color.shape[0] // 2, covered, 0] / 255.0
        d = np.linalg.norm(light.position - world[covered], axis=1)
        n_dot_l = (light.position[1] - world[covered, 1]) / d  # the plane's normal is +y
        scale = float(light.diffuse[0] * s.objects[0].material.diffuse[0])
        measured = red / (scale * n_dot_l)  # f_att read back from the image
        order = np.argsort(d)
        label = f"c = ({c[0]:g}, {c[1]:g}, {c[2]:g})"
        panels.append(Panel(f"c{i + 1}", label, t.color))
        series.append(Series(f"{label} measured", d[order], measured[order]))
        if c[0] + c[1] * d.min() + c[2] * d.min() ** 2 < 1:  # the clamp acts: show what it cuts
            series.append(Series(f"{label}: 1/(c1 + c2 d + c3 d^2), no min", d[order],
                                 f_att(c, d[order], clamp=False), dashed=True))
            roots = np.roots([c[2], c[1], c[0] - 1])
            edge = max(x.real for x in roots if abs(x.imag) < 1e-12)
            levels = np.round(red * 255)
            held = d[levels >= np.round(scale * n_dot_l * 255) - 1]  # within a level of f_att = 1
            r.add(f"{label}: the min holds f_att at 1 for d up to (formula / measured, ±1 level)",
                  f"{edge:.2f} / {held.max():.2f}", f"clamp_{i + 1}", [float(edge), float(held.max())])
        deviation = np.abs(measured - f_att(c, d)) * scale * n_dot_l * 255  # in levels of red
        worst = max(worst, float(deviation.max()))
        r.add(f"{label}: f_att at d = {d.min():.2f} / at the edge, d = {d.max():.2f} (measured)",
              f"{measured[d.argmin()]:.3f} / {measured[d.argmax()]:.3f}", f"f_edge_{i + 1}",
              float(measured[d.argmax()]))
    plot = line_plot(series, (2 * g.size[0], g.size[1]), "f_att against the distance d to the light",
                     "d (world units)", "f_att", (0.0, 2.0))
    panels.append(Panel("profile", "f_att read back from the middle row, against d", plot))
    r.panels = panels
    r.caption = ("f_att = min(1 / (c1 + c2·d + c3·d²), 1): a plane under a point light at height 1 "
                 "with four (c1, c2, c3). Where c1 + c2·d + c3·d² < 1 the min holds f_att at 1 (the "
                 "last setting, its cut-off part dashed).")
    r.reference = "the slide's formula, at each pixel's analytic distance to the light"
    r.measures = ("f_att read back from the image: the red level over N·L (only diffuse light, kd·Id = 1), "
                  "against the distance d of that pixel's point to the light")
    r.add("largest |image − float64 equation| along the row", f"{worst:.2f} levels", "max_deviation", worst)
    return r


def spot_radii(world: np.ndarray, covered: np.ndarray, red: np.ndarray, centre: np.ndarray
               ) -> tuple[float, float]:
    """(core, cone) radius on the plane: farthest hit at full intensity, and farthest lit."""
    r = np.linalg.norm((world - centre)[:, [0, 2]], axis=1)
    core = r[covered & (red >= 254)]
    lit = r[covered & (red > 0)]
    return (float(core.max()) if core.size else 0.0), (float(lit.max()) if lit.size else 0.0)


def spotlight(g: Gallery, scene: Scene) -> Result:
    panels, series = [], []
    r = Result([], "")
    for i, s, light in _lights_one_at_a_time(scene):
        t, world, covered = centre_row_world(g, s)
        red = t.color[t.color.shape[0] // 2, :, 0]
        centre = light.position * [1.0, 0.0, 1.0]
        core, cone = spot_radii(world, covered, red, centre)
        height = float(light.position[1])
        label = f"cutoff {light.cutoff:g}°, beam {light.beam_width:g}°"
        panels.append(Panel(f"spot{i + 1}", label, t.color))
        series.append(Series(label, world[covered, 0], red[covered] / 255.0))
        r.add(f"{label}: core radius measured / h·tan(beam)",
              f"{core:.3f} / {height * np.tan(np.radians(light.beam_width)):.3f}", f"core_{i + 1}", core)
        r.add(f"{label}: cone radius measured / h·tan(cutoff)",
              f"{cone:.3f} / {height * np.tan(np.radians(light.cutoff)):.3f}", f"cone_{i + 1}", cone)
    plot = line_plot(series, (2 * g.size[0], g.size[1]), "f_spot along the middle row",
                     "x (world units)", "red / 255", (0.0, 1.0))
    panels.append(Panel("profile", "profile across the cone edge (measured)", plot))
    r.panels = panels
    r.reference = "h·tan(beam width) and h·tan(cutoff): the radii the angles give on the plane"
    r.measures = "the radius on the plane out to which it is at full intensity (core), and lit at all (cone)"
    r.caption = ("f_spot(L, direction, cutoff, beam width): a spot straight above a plane, lit "
                 "by ambient light only so that the image is f_spot itself: full intensity inside "
                 "the beam width, a linear ramp in angle out to the cutoff, zero outside.")
    return r


def _setting(light) -> str:
    c = light.attenuation
    return f"c = ({c[0]:g}, {c[1]:g}, {c[2]:g})"


def attenuation_live(scene: Scene) -> LiveSpec:
    """Each (c1, c2, c3) of the file in turn (each its own program: attenuated or not)."""
    return LiveSpec([Variant(_setting(light), s) for _, s, light in _lights_one_at_a_time(scene)],
                    "attenuation setting")


def spotlight_live(scene: Scene) -> LiveSpec:
    return LiveSpec([Variant(f"cutoff {light.cutoff:g}°, beam {light.beam_width:g}°", s)
                     for _, s, light in _lights_one_at_a_time(scene)], "spot")
