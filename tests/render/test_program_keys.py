"""Every program the key generator can produce compiles and links on the driver (issue #19).

A program key (app/render/variants.py) is the mode, the scene's structure (light counts
per type, attenuation, specular, two-sided), the normal encoding, the diagnostic variant,
flat's path and the normalisations proved fast. Every combination the generator can
produce is compiled here, with the light counts at their edges (none, one of each type
alone, one of each together, 16 of one type, 16 mixed): a count between changes only a
constant loop bound. Attenuation exists only with a point or spot light, the fast view
only in Phong, the fast normal never on flat's geometry path (fast_normalizations), and
the CPU clip path's own programs (eye-space vertices, Gouraud's feedback) are compiled
for every key they can be asked for.
"""

import itertools

import pytest

from app.geometry.normal_encoding import NORMAL_ENCODINGS
from app.render.clip import eye_spec, feedback_spec
from app.render.programs import ProgramCache
from app.render.request import FLAT_PATHS, SHADER_KINDS
from app.render.variants import Structure, program_key
from app.scene.contract import MODES

pytestmark = pytest.mark.slow  # about 2,000 programs: a minute or two of the driver's compiler

COUNTS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1), (16, 0, 0), (0, 16, 0),
          (0, 0, 16), (5, 5, 6)]
FAST_SETS = [frozenset(), frozenset({"view"}), frozenset({"normal"}), frozenset({"view", "normal"})]


def structures() -> list[Structure]:
    out = []
    for (d, p, s), specular, two_sided in itertools.product(COUNTS, (False, True), (False, True)):
        for attenuation in ((False, True) if p + s else (False,)):
            out.append(Structure(d, p, s, attenuation, specular, two_sided))
    return out


def fast_sets(mode: str, flat_path: str) -> list[frozenset[str]]:
    """What fast_normalizations can return for `mode` (never V outside Phong; never N on
    flat's geometry path, which derives N from the edges)."""
    sets = [f for f in FAST_SETS if mode == "phong" or "view" not in f]
    return [f for f in sets if not (mode == "flat" and flat_path == "geometry" and "normal" in f)]


def producible_keys() -> list:
    keys = []
    for mode, shaders in itertools.product(MODES, SHADER_KINDS):
        shapes = structures() if shaders == "specialised" else [Structure()]
        paths = FLAT_PATHS if mode == "flat" else ("vertex",)
        encodings = NORMAL_ENCODINGS if mode != "flat" else ("float32",)
        for s, encoding, diagnostic, path in itertools.product(shapes, encodings, (False, True), paths):
            for fast in fast_sets(mode, path):
                keys.append(program_key(mode, s, shaders, encoding, diagnostic, path, fast))
    return list(dict.fromkeys(keys))


def test_every_producible_program_compiles_and_links(gl_ctx):
    keys = producible_keys()
    specs = {k.spec for k in keys} | {eye_spec(k) for k in keys}
    specs |= {feedback_spec(k) for k in keys if k.mode == "gouraud"}
    cache = ProgramCache(gl_ctx)
    try:
        for spec in sorted(specs, key=repr):
            program = cache.get(spec)  # ShaderCompileError names the file and line
            assert spec.varyings or "f_color" in str(cache.sources[spec]["fragment_shader"].text)
            assert program.glo > 0
        assert cache.compile_count == len(specs) > 1500
    finally:
        cache.release()


def test_the_enumeration_holds_what_a_scene_can_ask_for():
    """Spot checks that the enumeration is the generator's space: the keys of real scenes."""
    keys = set(producible_keys())
    s = Structure(0, 1, 0, attenuation=True, specular=True, two_sided=True)
    assert program_key("phong", s, "specialised", "octahedral", True, "vertex",
                       frozenset({"view", "normal"})) in keys
    assert program_key("flat", Structure(16, 0, 0), "specialised", "float32", False, "geometry",
                       frozenset()) in keys
    assert program_key("gouraud", Structure(), "uber", "packed", False, "vertex",
                       frozenset({"normal"})) in keys
