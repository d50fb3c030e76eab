"""`pip install .` into a fresh venv: the wheel carries shaders/ and assets/."""

import venv

import numpy as np
import pytest
from PIL import Image

from tests.support.cli import REPO, run

pytestmark = pytest.mark.slow  # a wheel build and a pip install into a fresh venv


def test_pip_install_renders_from_another_directory(tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    pip = run([str(py), "-m", "pip", "install", "-q", str(REPO)], cwd=tmp_path, idle_s=300,
              cpu_s=1800)
    assert pip.returncode == 0, pip.stderr[-2000:]
    work = tmp_path / "elsewhere"
    work.mkdir()
    clean_env = {"PATH": f"{env_dir / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    r = run([str(env_dir / "bin" / "shadelab"), "render", "--size", "64x48", "--out", "x.png"],
            cwd=work, env=clean_env)
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(work / "x.png"))
    assert img.shape == (48, 64, 3) and img.std() > 5
    # the installed package really uses its own copy, not this checkout
    where = run([str(py), "-c", "import app.resources as r; print(r.shader_dir())"], cwd=work,
                env=clean_env)
    assert str(REPO) not in where.stdout and "site-packages" in where.stdout
    # the lecture on a bare install: figure 13's fandisk.obj and the page's live-view script ship
    r = run([str(env_dir / "bin" / "shadelab"), "lecture", "--out", "g", "--only", "13",
             "--size", "64x64"], cwd=work, env=clean_env)  # the lecture's smallest panel
    assert r.returncode == 0, r.stderr
    assert (work / "g" / "13-real-edges-fandisk-40.png").is_file()
    assert "function View(root)" in (work / "g" / "index.html").read_text()
