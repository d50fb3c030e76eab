"""Take docs/viewer/*.png, the screenshots of docs/viewer.md, and print the HUD's shares.

    .venv/bin/python docs/shoot_viewer.py            # needs xvfb-run (Xvfb) for the shots
    .venv/bin/python docs/shoot_viewer.py --shares   # the share table only (headless)

Each picture is `shadelab view [SCENE]` at its default window in an Xvfb screen, played
by the viewer's own `--script` (the keys a user presses, then Shift+S: the window with
its HUD), one fresh viewer a picture. The shares are what the HUD's boxes cover of the
window (their area over the window's), measured in a headless window as
tests/viewer/test_layout.py measures them.
"""

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "viewer"
MESHES = REPO / "assets" / "meshes"
SCREEN = "-screen 0 1920x1080x24"
AUTO_FRAMES = 500  # llvmpipe on 2 cores: auto's still decision is drawn within ~15 s

# name: (scene, the script's keys and frames before Shift+S)
SHOTS = {
    "default": (None, ["frame 40"]),
    "teapot": (MESHES / "teapot.stl", ["frame 40"]),
    "full": (None, ["frame 20", "key U", "frame 20"]),
    "help": (MESHES / "teapot.stl", ["frame 20", "key H", "frame 10"]),
    "split": (None, ["frame 20", "key B", "frame 20"]),
    "difference-phong": (None, ["frame 20", "key D", "frame 20"]),
    "auto": (None, ["frame 20", "key A", f"frame {AUTO_FRAMES}"]),
    "auto-full": (None, ["frame 20", "key A", f"frame {AUTO_FRAMES}", "key U", "frame 10"]),
}
# what the share table reports: (scene, size), then the keys of each column
SHARE_SCENES = {"bundled, 800x500": (None, (800, 500)),
                "bunny.ply, 640x480": (MESHES / "bunny.ply", (640, 480)),
                "teapot.stl, 640x480": (MESHES / "teapot.stl", (640, 480))}
SHARE_COLUMNS = {"compact": [], "after a key": ["RIGHT"], "auto on": ["A"], "full (`U`)": ["U"],
                 "keys (`H`)": ["H"]}


def shoot(name: str, scene: Path | None, steps: list[str], folder: Path) -> Path:
    """One viewer run under xvfb-run: the steps, Shift+S, quit; the screenshot's path."""
    script = folder / f"{name}.txt"
    script.write_text("\n".join([*steps, "key shift+S", "frame 3", "quit"]) + "\n")
    shots = folder / name
    shots.mkdir()
    command = ["xvfb-run", "-a", "-s", SCREEN, sys.executable, "-m", "app", "view",
               *([str(scene)] if scene else []), "--script", str(script),
               "--screenshot-dir", str(shots)]
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True, check=False)
    found = [line.removeprefix("screenshot: ") for line in done.stdout.splitlines()
             if line.startswith("screenshot: ")]
    if done.returncode != 0 or len(found) != 1:
        raise SystemExit(f"{name}: rc {done.returncode}, {done.stdout}{done.stderr}")
    return Path(found[0])


def shares() -> None:
    """The HUD's boxes over the window, per scene and column, as a markdown table."""
    from app.platforms.headless import create_context
    from app.platforms.headless_window import HeadlessWindow
    from app.viewer.controller import ViewerController
    from app.viewer.hooks import WindowHooks
    from app.viewer.options import ViewerOptions
    from app.viewer.scene_source import SceneSource

    context = create_context("auto")
    print("| scene, window | " + " | ".join(SHARE_COLUMNS) + " |")
    print("|---|" + "---:|" * len(SHARE_COLUMNS))
    for label, (scene, size) in SHARE_SCENES.items():
        cells = []
        for keys in SHARE_COLUMNS.values():
            window = HeadlessWindow(size, context=context)
            with tempfile.TemporaryDirectory() as shots:
                controller = ViewerController(window.ctx, SceneSource(scene),
                                              ViewerOptions(screenshot_dir=Path(shots)),
                                              WindowHooks.of(window, announce=lambda _: None))
                window.attach(controller)
                now = 1 / 60
                window.frame(now)
                for key in keys:
                    window.key(key)
                    for _ in range(3):
                        now += 1 / 60
                        window.frame(now)
                boxes = controller.hud.boxes
                share = sum(b.area for b in boxes) / (size[0] * size[1])
                pages = controller.hud.placement.help_pages
                cells.append(f"{100 * share:.1f} %" + (f", {pages} pages" if pages > 1 else ""))
                controller.release()
            window.release()
        print(f"| {label} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shares", action="store_true", help="the share table only")
    parser.add_argument("names", nargs="*", help=f"pictures to take (default all: {', '.join(SHOTS)})")
    args = parser.parse_args()
    if not args.shares:
        with tempfile.TemporaryDirectory() as tmp:
            for name in args.names or SHOTS:
                scene, steps = SHOTS[name]
                shutil.copyfile(shoot(name, scene, steps, Path(tmp)), OUT / f"{name}.png")
                print(f"docs/viewer/{name}.png")
    shares()


if __name__ == "__main__":
    main()
