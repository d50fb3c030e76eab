"""The key map: every key is a GLFW key, and docs/keys.md is the table generated from it."""

import re
import sys

from app.platforms.glfw_window import KEY_NAMES
from app.viewer import keymap
from app.viewer.commands import CycleMode, Screenshot
from tests.support.cli import REPO, run


def test_every_key_is_a_glfw_key_and_lookup_honours_shift():
    names = set(KEY_NAMES.values())
    for binding in keymap.KEYMAP:
        for key in binding.keys:
            assert key.removeprefix("shift+") in names, key
    assert keymap.lookup("S", shift=True).command == Screenshot(hud=True)
    assert keymap.lookup("S").command == Screenshot()
    assert keymap.lookup("TAB").command == keymap.lookup("M").command == CycleMode()


def test_docs_keys_md_is_the_generated_table():
    """docs/keys.md is written by `python -m app.viewer.keymap > docs/keys.md`."""
    assert (REPO / "docs" / "keys.md").read_text() == keymap.markdown_table()


def test_the_key_table_has_every_binding_in_the_keymaps_words():
    """Read the Markdown back (cells split at unescaped |, code marks dropped): the keymap's rows."""
    rows = []
    for line in keymap.markdown_table().splitlines():
        if line.startswith("| ") and "---" not in line:
            cells = re.split(r"(?<!\\)\|", line)[1:-1]
            rows.append(tuple(c.strip().replace("`", "").replace("\\|", "|") for c in cells))
    expected = [("Key", "Action"), *[(b.label, b.help) for b in keymap.KEYMAP],
                ("Mouse", "Action"), *keymap.MOUSE_HELP]
    assert rows == expected


def test_key_table_script_prints_the_table():
    done = run([sys.executable, "-m", "app.viewer.keymap"], cwd=REPO)
    assert done.returncode == 0 and done.stdout == keymap.markdown_table()
