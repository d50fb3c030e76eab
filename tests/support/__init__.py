"""The suite's support code, imported one way: `from tests.support.<module> import ...`.

tests/ is a package (tests/__init__.py), so pytest's default "prepend" import mode
puts the repository root on sys.path and `tests.support` resolves the same from
pytest, from a script run as `python tests/oracles/measure_numerics.py`, and without an
editable install.

- meshes: where the public test meshes are (assets/meshes, committed).
- numerics: the GLSL equation harness, float render targets and the float64
  references of each mode (the flat-mode rule is written here, once).
- viewer: the viewer in a headless window, or for real in Xvfb with xdotool.
"""
