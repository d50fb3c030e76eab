"""What each guard of the lighting equation costs: Phong frames with one guard replaced
by its plain, unguarded form, timed round-robin in one run (`python -m app.bench.guards`).

The variants are lighting.glsl with one function body swapped, compiled from a
copy of shaders/ in a temporary folder; they measure, and are never drawn with
otherwise. A guard whose plain form is no faster costs nothing worth removing.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from app.adaptive.timing import TimingLoop, round_robin
from app.argparsing import size_arg
from app.bench.command import FRAMES_ARG, WARMUP_ARG, csv_of, faces_arg, one_of
from app.bench.machine import load_average
from app.bench.matrix import bench_scene, rings_for_faces, sphere_faces
from app.files import read_input
from app.resources import shader_dir
from app.scene.contract import MODES

_MAX_SHADER = 1 << 20  # bytes of an --against file
# guard -> (function signature in lighting.glsl, its plain body)
PLAIN = {
    "safe_normalize": ("vec3 safe_normalize(vec3 v)", "return normalize(v);"),
    "specular special cases": ("float specular_factor(float n_dot_h, float n_dot_l, float n, float x)",
                               "return n_dot_l > 0.0 ? pow(max(n_dot_h, 0.0), n) : 0.0;"),
    "attenuation branches": ("float attenuation(vec3 c, float d)",
                             "return 1.0 / max(c.x + c.y * d + c.z * d * d, 1.0);"),
}


def replace_body(text: str, signature: str, body: str) -> str:
    """`text` with the function `signature`'s body (up to its closing brace at column 0) replaced."""
    start = text.index(signature)
    open_brace = text.index("{", start)
    end = text.index("\n}\n", open_brace)
    return text[:open_brace + 1] + "\n    " + body + text[end:]


# guard -> (text in lighting.glsl, its plain replacement)
PLAIN_TEXT = {
    # the lecture's spot angle, acos: cheaper to write, and wrong below ~3e-4 rad
    "spot cone by acos": ("spot_factor(atan(length(cross(-L, light.direction)), c),",
                          "spot_factor(acos(c),"),
}


def variant_dirs(root: Path, against: Path | None = None) -> dict[str, Path]:
    """A copy of shaders/ per variant: as shipped, each guard plain, all plain, and
    `against` (another lighting.glsl, e.g. an earlier commit's) where given."""
    source = (shader_dir() / "lighting.glsl").read_text()
    texts = {"as shipped": source}
    if against is not None:
        texts[f"{against.name} (--against)"] = read_input(against, _MAX_SHADER).decode()
    every = source
    for guard, (signature, body) in PLAIN.items():
        texts[f"plain {guard}"] = replace_body(source, signature, body)
        every = replace_body(every, signature, body)
    for guard, (old, new) in PLAIN_TEXT.items():
        if old not in source:
            raise ValueError(f"lighting.glsl no longer contains {old!r}")
        texts[guard] = source.replace(old, new)
    every = every.replace(*PLAIN_TEXT["spot cone by acos"])
    texts["all plain"] = every
    dirs = {}
    for i, (name, text) in enumerate(texts.items()):
        d = root / f"v{i}"
        shutil.copytree(shader_dir(), d)
        (d / "lighting.glsl").write_text(text)
        dirs[name] = d
    return dirs


def time_guards(faces: int, sizes, frames: int, warmup: int, mode: str,
                against: Path | None = None) -> list[str]:
    from app.platforms.headless import create_context
    from app.render.renderer import Renderer

    rings = rings_for_faces(faces)
    lines = [f"{mode}, {sphere_faces(rings)} faces, the bench scene (a point and a spot light); "
             f"load average {load_average()}", "",
             "| size | variant | ms median [p25–p75] | / as shipped (paired) |", "|---|---|---:|---:|"]
    with tempfile.TemporaryDirectory() as tmp, create_context("egl") as headless:
        renderers = {}
        for name, d in variant_dirs(Path(tmp), against).items():
            renderers[name] = Renderer(headless.ctx, shader_dir=d)
            renderers[name].load(bench_scene(rings, 64.0))
        for size in sizes:
            timer = TimingLoop(headless.ctx, size)
            runs = {name: (lambda r=r, t=timer: t.wall(mode, r)) for name, r in renderers.items()}
            samples = {k: np.array(v) for k, v in round_robin(runs, frames, warmup).items()}
            base = samples["as shipped"]
            for name, ms in samples.items():
                q = np.percentile(ms, [25, 50, 75])
                ratio = np.median(ms / base)
                lines.append(f"| {size[0]}x{size[1]} | {name} | {q[1]:.1f} [{q[0]:.1f}–{q[2]:.1f}] "
                             f"| {ratio:.3f} |")
            timer.release()
        for r in renderers.values():
            r.release()
    lines.append(f"\nload average at end {load_average()}")
    return lines


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m app.bench.guards", description=__doc__.splitlines()[0])
    # the benches' bounded types: a huge or negative count is one argparse line, not a hang
    p.add_argument("--faces", type=faces_arg, default=20_000)
    p.add_argument("--sizes", type=csv_of(size_arg), default=[(512, 512), (1920, 1080)])
    p.add_argument("--frames", type=FRAMES_ARG, default=20)
    p.add_argument("--warmup", type=WARMUP_ARG, default=3)
    p.add_argument("--mode", type=one_of(MODES), default="phong")
    p.add_argument("--against", type=Path, help="another lighting.glsl to time beside (before/after)")
    a = p.parse_args(argv)
    print("\n".join(time_guards(a.faces, a.sizes, a.frames, a.warmup, a.mode, a.against)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
