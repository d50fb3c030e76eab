"""The viewer's key map, as data: shown on screen with H / F1, and docs/keys.md is generated
from it (`python -m app.viewer.keymap > docs/keys.md`; a test keeps the two equal).

Key names are GLFW's key tokens without the ``KEY_`` prefix (``"M"``, ``"TAB"``,
``"LEFT_BRACKET"``, ``"KP_ADD"``). GLFW reports physical keys in US layout, so
``+`` is the ``EQUAL`` key (with or without Shift) or the keypad's ``KP_ADD``.
A key written ``"shift+S"`` only matches with Shift held; a plain ``"S"``
matches with or without it unless a shift binding of the same key exists.
"""

from dataclasses import dataclass

from app.viewer import commands as c


@dataclass(frozen=True)
class Binding:
    """Keys that trigger one command, and the line shown in the help overlay."""

    keys: tuple[str, ...]
    command: c.Command    # what app/viewer/actions.py performs
    label: str            # how the keys are written for people
    help: str
    repeat: bool = False  # also fires on key auto-repeat (adjustments, not toggles)


KEYMAP: tuple[Binding, ...] = (
    Binding(("1", "KP_1", "F"), c.SetMode("flat"), "1 / F", "flat shading (lighting once per face)"),
    Binding(("2", "KP_2", "G"), c.SetMode("gouraud"), "2 / G", "Gouraud shading (once per vertex)"),
    Binding(("3", "KP_3", "P"), c.SetMode("phong"), "3 / P", "Phong shading (once per fragment)"),
    Binding(("M", "TAB"), c.CycleMode(), "M / Tab", "cycle flat -> Gouraud -> Phong"),
    Binding(("A",), c.ToggleAuto(), "A", "auto: per object mode and detail within the frame budget "
            "while moving, the error budget when still"),
    Binding(("B",), c.ToggleView("split"), "B", "split view: flat, Gouraud and Phong side by side"),
    Binding(("D",), c.ToggleView("difference"), "D", "difference view: |mode - Phong| as a heat "
            "map (1 / 2 pick the mode compared)"),
    Binding(("N",), c.CycleNormals(), "N", "normals: off / vertex / face / both (a spaced subset)"),
    Binding(("W",), c.ToggleWireframe(), "W", "wireframe overlay"),
    Binding(("C",), c.CycleCrease(), "C", "normals: the file's / split at the crease angle / "
            "smooth, no split"),
    Binding(("LEFT_BRACKET",), c.ChangeCreaseAngle(-5), "[",
            "crease angle down 5 degrees (and split at it)", True),
    Binding(("RIGHT_BRACKET",), c.ChangeCreaseAngle(5), "]",
            "crease angle up 5 degrees (and split at it)", True),
    Binding(("EQUAL", "KP_ADD"), c.ChangeShininess(1), "+", "shininess up (all materials)", True),
    Binding(("MINUS", "KP_SUBTRACT"), c.ChangeShininess(-1), "-", "shininess down", True),
    Binding(("L",), c.NextLight(), "L", "select the next light"),
    Binding(("LEFT",), c.MoveLight("yaw", -1), "Left", "swing the selected light left", True),
    Binding(("RIGHT",), c.MoveLight("yaw", 1), "Right", "swing the selected light right", True),
    Binding(("UP",), c.MoveLight("pitch", 1), "Up", "swing the selected light up", True),
    Binding(("DOWN",), c.MoveLight("pitch", -1), "Down", "swing the selected light down", True),
    Binding(("O",), c.ToggleLight(), "O", "selected light on / off"),
    Binding(("X",), c.ToggleMultisampling(), "X", "anti-aliasing (multisampling) on / off"),
    Binding(("S",), c.Screenshot(), "S", "screenshot of the 3D view (no HUD) to a new PNG"),
    Binding(("shift+S",), c.Screenshot(hud=True), "Shift+S", "screenshot of the window, HUD included"),
    Binding(("E",), c.SaveScene(), "E", "save the view (camera, lights, scene) as a new TOML"),
    Binding(("R",), c.ResetCamera(), "R", "reset the camera"),
    Binding(("V",), c.ToggleVsync(), "V", "vsync on / off"),
    Binding(("H", "F1"), c.Help(), "H / F1", "this help; again: its next page, then hide it"),
    Binding(("U",), c.CycleHud(), "U", "HUD: compact (one or two lines) / full panel / off"),
    Binding(("F12",), c.DebugStats(), "F12", "print debug counters (GL objects, memory) as JSON"),
    Binding(("ESCAPE", "Q"), c.Quit(), "Esc / Q", "quit"),
)

MOUSE_HELP: tuple[tuple[str, str], ...] = (
    ("left drag", "orbit around the target"),
    ("right / middle drag", "pan"),
    ("scroll", "zoom"),
    ("drop a file", "load a mesh (or a .toml scene)"),
)


def _index(keymap: tuple[Binding, ...]) -> dict[tuple[str, bool | None], Binding]:
    table: dict[tuple[str, bool | None], Binding] = {}
    for binding in keymap:
        for key in binding.keys:
            shift = key.startswith("shift+")
            table[(key.removeprefix("shift+"), True if shift else None)] = binding
    return table


_TABLE = _index(KEYMAP)


def lookup(key: str, shift: bool = False) -> Binding | None:
    """The binding of a key (GLFW token name), preferring a shift binding when Shift is held."""
    if shift and (key, True) in _TABLE:
        return _TABLE[(key, True)]
    return _TABLE.get((key, None))


def help_lines() -> list[str]:
    """The key and mouse map as "keys<TAB>what" lines (the HUD aligns the columns and adds
    a title line with the page)."""
    lines = [f"{b.label}\t{b.help}" for b in KEYMAP]
    return lines + [""] + [f"{m}\t{h}" for m, h in MOUSE_HELP]


def markdown_table() -> str:
    """docs/keys.md: every binding and mouse gesture, in the words of the help overlay."""
    lines = ["# Viewer keys", "",
             "Generated from app/viewer/keymap.py by `python -m app.viewer.keymap > docs/keys.md`;",
             "`H` / `F1` shows the same list in the viewer.", "",
             "| Key | Action |", "| --- | --- |"]
    lines += [f"| {_cell(b.label)} | {_escape(b.help)} |" for b in KEYMAP]
    lines += ["", "| Mouse | Action |", "| --- | --- |"]
    lines += [f"| {m} | {_escape(h)} |" for m, h in MOUSE_HELP]
    return "\n".join(lines) + "\n"


def _cell(label: str) -> str:
    """`1` / `F`: each key as code, the separators as text."""
    return " / ".join(f"`{key}`" for key in label.split(" / "))


def _escape(text: str) -> str:
    return text.replace("|", "\\|")


if __name__ == "__main__":
    print(markdown_table(), end="")
