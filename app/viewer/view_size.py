"""How large the viewer draws: the window's framebuffer, clamped to what the driver and the
memory budget allow (and to the screen, where the window knows it).

A window can be resized past every limit (`xdotool windowsize 16384 16384`, a window
manager, `--size`): the multisampled target then cannot be completed and a frame of
16384 x 16384 on llvmpipe takes seconds. The view is drawn at the largest size that
fits, in the window's lower-left corner, with a HUD note saying so.
"""

from __future__ import annotations

from collections.abc import Mapping

from app.scene.budget import TARGET_BYTES_PER_SAMPLE, human

# What a view of one pixel holds besides the window's own framebuffer: the difference
# view's two colour + depth targets (16 B) and a screenshot's readback with its copies.
VIEW_BYTES_PER_PIXEL = 16 + 9


def driver_max(info: Mapping[str, object]) -> tuple[int, int]:
    """The largest (width, height) the viewer's targets may have: renderbuffers (the
    multisampled view), textures (the difference view) and the viewport."""
    side = min(int(info["GL_MAX_RENDERBUFFER_SIZE"]), int(info["GL_MAX_TEXTURE_SIZE"]))
    viewport = info["GL_MAX_VIEWPORT_DIMS"]
    return min(side, int(viewport[0])), min(side, int(viewport[1]))


def view_bytes(size: tuple[int, int], samples: int) -> int:
    """The memory a view of `size` drawn with `samples` needs beyond the window's framebuffer."""
    per_pixel = VIEW_BYTES_PER_PIXEL + (TARGET_BYTES_PER_SAMPLE * samples if samples else 0)
    return int(size[0]) * int(size[1]) * per_pixel


def fit_view(size: tuple[int, int], largest: tuple[int, int], samples: int,
             limit: int | None) -> tuple[tuple[int, int], str]:
    """The size to draw a `size` framebuffer at, and why it is smaller ('' if it is not).

    Both sides scaled down together, keeping the shape, until each is within `largest`
    (the driver's, or the screen's) and `view_bytes` fits `limit` (None: no budget)."""
    w, h = (max(int(v), 0) for v in size)
    fw, fh, why = w, h, ""
    if w > largest[0] or h > largest[1]:
        fw, fh = _scaled(w, h, min(largest[0] / w, largest[1] / h))
        why = f"the most this driver and screen draw is {largest[0]}x{largest[1]}"
    if limit is not None and fw and fh and view_bytes((fw, fh), samples) > limit:
        fw, fh = _scaled(fw, fh, (limit / view_bytes((fw, fh), samples)) ** 0.5)
        while view_bytes((fw, fh), samples) > limit and (fw > 1 or fh > 1):
            fw, fh = max(fw - 1, 1), max(fh - 1, 1)
        aa = f" with {samples}x anti-aliasing" if samples else ""
        why = (f"{w}x{h}{aa} needs "
               f"{human(view_bytes((w, h), samples))}, over the {human(limit)} memory limit")
    return (fw, fh), why


def _scaled(w: int, h: int, scale: float) -> tuple[int, int]:
    """Both sides times `scale` (< 1), rounded down: the shape kept, at least 1 x 1."""
    return max(int(w * scale), 1), max(int(h * scale), 1)


def fit_note(window: tuple[int, int], drawn: tuple[int, int], why: str) -> str:
    """The HUD's line for a clamped view."""
    return (f"note: window {window[0]}x{window[1]}: the view is drawn at {drawn[0]}x{drawn[1]} "
            f"in its lower-left corner ({why})")


class ViewFit:
    """A window's drawn size, refitted when the window, the screen or the anti-aliasing
    changes (X toggles it): cheap enough to ask every frame."""

    def __init__(self, largest: tuple[int, int], limit: int | None) -> None:
        self.largest, self.limit = largest, limit  # the driver's (driver_max); bytes
        self.size = (0, 0)
        self._key: tuple | None = None

    def update(self, window: tuple[int, int], screen: tuple[int, int] | None,
               samples: int) -> str:
        """Refit `size`; the HUD note when it is new and smaller than `window`, else ''."""
        largest = self.largest if screen is None else \
            (min(self.largest[0], screen[0]), min(self.largest[1], screen[1]))
        key = (tuple(window), largest, samples)
        if key == self._key:
            return ""
        self._key = key
        self.size, why = fit_view(window, largest, samples, self.limit)
        return fit_note(window, self.size, why) if why else ""
