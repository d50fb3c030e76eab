"""The public test meshes: the copies committed in assets/meshes (SOURCES.md there).

Nothing outside the checkout is read: a clone from a forge has nothing beside it.
"""

from pathlib import Path

from app.resources import bundled_meshes

MESH_DIR: Path = bundled_meshes()
