"""Offscreen framebuffers: RGBA8 colour (optionally multisampled), float targets, depth."""

import moderngl
import numpy as np

from app.errors import ShadelabError


class OffscreenTarget:
    """A framebuffer of one size; colour plus, on request, two RGBA32F targets.

    Multisampled colour is resolved into a single-sample copy before reading.
    Readbacks flip rows so that row 0 is the top of the image (GL's is the bottom).
    """

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], samples: int = 0,
                 floats: bool = False) -> None:
        check_samples(ctx, samples)
        self.ctx, self.size, self.samples, self.floats = ctx, tuple(size), samples, floats
        self._objects: list = []
        self.fbo = self._resolved = None
        try:
            self._build(ctx, samples, floats)
        except moderngl.Error as exc:  # e.g. a multisampled target this large is incomplete
            self.release()
            w, h = self.size
            raise ShadelabError(f"render.samples = {samples} at {w}x{h}: this OpenGL driver cannot "
                                f"create that target ({exc}); use fewer samples or a smaller size"
                                ) from None

    def _build(self, ctx: moderngl.Context, samples: int, floats: bool) -> None:
        color = [ctx.renderbuffer(self.size, 4, samples=samples)]
        self._objects += color
        if floats:
            color += [ctx.renderbuffer(self.size, 4, dtype="f4", samples=samples) for _ in range(2)]
            self._objects += color[1:]
        depth = ctx.depth_renderbuffer(self.size, samples=samples)
        self._objects.append(depth)
        self.fbo = ctx.framebuffer(color_attachments=color, depth_attachment=depth)
        if samples:
            rb = ctx.renderbuffer(self.size, 4)
            self._objects.append(rb)
            self._resolved = ctx.framebuffer(color_attachments=[rb])

    def matches(self, size: tuple[int, int], samples: int, floats: bool) -> bool:
        return self.size == tuple(size) and self.samples == samples and self.floats == floats

    def clear(self, background: np.ndarray) -> None:
        """Bind and clear; background alpha 0 so coverage is visible in alpha."""
        self.fbo.use()
        self.fbo.clear(*[float(c) for c in background], 0.0, depth=1.0)

    def read_color(self) -> np.ndarray:
        """(H, W, 3) uint8, row 0 at the top."""
        return self._read_8bit(3)

    def read_rgba(self) -> np.ndarray:
        """(H, W, 4) uint8 of the colour target, alpha included (coverage), row 0 at the top."""
        return self._read_8bit(4)

    def _read_8bit(self, components: int) -> np.ndarray:
        fbo = self.fbo
        if self._resolved is not None:
            self.ctx.copy_framebuffer(self._resolved, self.fbo)
            fbo = self._resolved
        w, h = self.size
        data = fbo.read(components=components, attachment=0, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, components)[::-1].copy()

    def read_float(self, attachment: int) -> np.ndarray:
        """(H, W, 4) float32 of a float target, row 0 at the top."""
        w, h = self.size
        data = self.fbo.read(components=4, attachment=attachment, dtype="f4", alignment=1)
        return np.frombuffer(data, np.float32).reshape(h, w, 4)[::-1].copy()

    def release(self) -> None:
        for fbo in (self._resolved, self.fbo):
            if fbo is not None:
                fbo.release()
        for obj in self._objects:
            obj.release()
        self._objects = []


def supported_samples(ctx: moderngl.Context) -> list[int]:
    """Sample counts a target may have here: 0 (off), 1, and powers of two to ctx.max_samples."""
    counts, n = [0, 1], 2
    while n <= ctx.max_samples:
        counts.append(n)
        n *= 2
    return counts


def check_samples(ctx: moderngl.Context, samples: int) -> None:
    """Refuse (never round) a sample count the driver does not offer: the image would differ."""
    allowed = supported_samples(ctx)
    if samples not in allowed:
        raise ShadelabError(f"render.samples = {samples}: this OpenGL driver supports "
                            f"{', '.join(map(str, allowed))}")
