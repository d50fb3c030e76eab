"""Where the shared test meshes (shared/meshes) are."""

import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def shared_mesh_candidates() -> list[Path]:
    """$SHADELAB_SHARED_MESHES, beside the repository, or beside the repository a local
    clone was made from (`git clone . /tmp/x`), in that order."""
    found = [Path(os.environ["SHADELAB_SHARED_MESHES"])] if "SHADELAB_SHARED_MESHES" in os.environ else []
    found.append(REPO.parent / "shared" / "meshes")
    origin = subprocess.run(["git", "-C", str(REPO), "config", "--get", "remote.origin.url"],
                            capture_output=True, text=True).stdout.strip()
    if origin and Path(origin).is_dir():
        found.append(Path(origin).resolve().parent / "shared" / "meshes")
    return found


def find_mesh_dir() -> Path | None:
    """The first candidate that is a folder, or None."""
    return next((path for path in shared_mesh_candidates() if path.is_dir()), None)
