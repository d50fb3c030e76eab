"""The one way to upload uniforms: per object, per light, per material, or any named values.

A driver optimises unused uniforms away and moderngl then raises KeyError for
them, so every write goes through `set_uniform`, which skips names the
program does not have. The renderer, the viewer's overlays and the tests'
GLSL harness all upload through here, so a program sees the same values,
converted the same way (float32, matrices column-major), whoever draws.
"""

from collections.abc import Iterable, Mapping

import moderngl
import numpy as np

from app.scene.contract import Material
from app.scene.frame import EyeLight, ObjectFrame, light_products

LIGHT_VECTORS = ("position", "direction", "attenuation")
PRODUCTS = ("ambient", "diffuse", "specular")


def set_uniform(program: moderngl.Program, name: str, value: object) -> None:
    """Set a uniform if the program really has it (unused ones are optimised away)."""
    if name not in program:
        return
    if isinstance(value, np.ndarray):
        if value.shape in ((4, 4), (3, 3)):
            value = value.T  # moderngl takes matrices column-major
        value = tuple(float(x) for x in value.astype(np.float32).ravel())
    program[name].value = value


def set_values(program: moderngl.Program, values: Mapping[str, object]) -> None:
    """Set each named value the program has."""
    for name, value in values.items():
        set_uniform(program, name, value)


def set_object(program: moderngl.Program, of: ObjectFrame) -> None:
    """The per-object matrices, and the winding sign a mirroring model matrix flips."""
    set_uniform(program, "u_mvp", of.mvp)
    set_uniform(program, "u_model_view", of.model_view)
    set_uniform(program, "u_normal_matrix", of.normal_matrix)
    set_uniform(program, "u_winding", -1.0 if of.mirrored else 1.0)


def set_material(program: moderngl.Program, m: Material, lights: Iterable[EyeLight]) -> None:
    """The material as lit by `lights` (in upload order): u_base (ke plus the directional
    lights' ambient), u_products[i] (light i's colours times the material's, in float64
    before the float32 upload) and u_shininess."""
    base, products = light_products(list(lights), m)
    set_uniform(program, "u_base", base)
    for i, product in enumerate(products):
        for name in PRODUCTS:
            set_uniform(program, f"u_products[{i}].{name}", getattr(product, name))
    set_uniform(program, "u_shininess", float(m.shininess))


def set_lights(program: moderngl.Program, lights: Iterable[EyeLight]) -> None:
    """Upload `lights` in the given order (grouped by type) as u_lights[i]: where they
    are; their colours reach the shader through set_material's products."""
    for i, light in enumerate(lights):
        prefix = f"u_lights[{i}]."
        set_uniform(program, prefix + "type", light.code)
        for name in LIGHT_VECTORS:
            set_uniform(program, prefix + name, _vector(getattr(light, name)))
        set_uniform(program, prefix + "cutoff", float(light.cutoff))
        set_uniform(program, prefix + "beam_width", float(light.beam_width))


def _vector(value: object) -> np.ndarray:
    """A scene value (array, list or tuple) as float64, rounded to float32 by set_uniform."""
    return np.asarray(value, dtype=np.float64)
