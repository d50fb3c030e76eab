"""LDR-ꟻLIP in numpy, with the reference's half computed once and reused by every candidate.

ꟻLIP (Andersson et al., HPG 2020) compares a test image with a reference in two
pipelines: colour (each image filtered by contrast-sensitivity kernels in YCxCz,
then a Hunt-adjusted HyAB distance in L*a*b*) and features (edges and points of
each image's luminance). Every filter sees one image only, so the reference's
filtered colour and feature magnitudes are the same for every candidate measured
against it: `FlipReference` keeps them, and `FlipReference.error_map(test)`
filters only the test image, and only over the rows and columns where it differs
from the reference (a pixel further than the filters reach from any difference
has ꟻLIP 0 exactly). All filters are separable, one pass per axis. The result equals
flip-evaluator's (the package the budget is stated in) to float32 rounding; a test
checks it (tests/adaptive/test_flip.py). Viewing condition: flip-evaluator's default,
a 0.7 m wide 3840-pixel display seen from 0.7 m (67 pixels per degree).
"""

from __future__ import annotations

import math

import numpy as np

PPD = 0.7 * (3840 / 0.7) * math.pi / 180.0
QC, QF, PC, PT = 0.7, 0.5, 0.4, 0.95
WHITE = np.array([0.950428545, 1.0, 1.088900371])  # D65, XYZ of linear RGB (1, 1, 1)
RGB_TO_XYZ = np.array([[10135552 / 24577794, 8788810 / 24577794, 4435075 / 24577794],
                       [2613072 / 12288897, 8788810 / 12288897, 887015 / 12288897],
                       [1425312 / 73733382, 8788810 / 73733382, 70074185 / 73733382]])
XYZ_TO_RGB = np.linalg.inv(RGB_TO_XYZ)
# Contrast sensitivity per opponent channel (achromatic, red-green, blue-yellow): a sum of
# Gaussians a * sqrt(pi / b) * exp(-pi^2 d^2 / b), d in degrees.
CSF = {"A": ((1.0, 0.0047), (0.0, 1e-5)), "RG": ((1.0, 0.0053), (0.0, 1e-5)),
       "BY": ((34.1, 0.04), (13.5, 0.025))}
FEATURE_WIDTH = 0.082  # degrees: peak to trough of the edge detector


def _csf_radius(ppd: float) -> int:
    widest = max(b for terms in CSF.values() for _, b in terms)
    return int(math.ceil(3.0 * math.sqrt(widest / (2.0 * math.pi ** 2)) * ppd))


def _feature_sd(ppd: float) -> float:
    return 0.5 * FEATURE_WIDTH * ppd


def reach(ppd: float = PPD) -> int:
    """How far (pixels) any of ꟻLIP's filters reaches at `ppd`."""
    return max(_csf_radius(ppd), int(math.ceil(3.0 * _feature_sd(ppd))))


def _csf_terms(channel: str, ppd: float) -> list[tuple[float, np.ndarray]]:
    """The channel's 2D kernel (normalised to sum 1) as a sum of weight * n ⊗ n."""
    r = _csf_radius(ppd)
    x = np.arange(-r, r + 1) / ppd
    terms, total = [], 0.0
    for a, b in CSF[channel]:
        if a == 0.0:
            continue
        e = np.exp(-math.pi ** 2 * x * x / b)
        c = a * math.sqrt(math.pi / b) * e.sum() ** 2
        terms.append((c, e / e.sum()))
        total += c
    return [(c / total, n) for c, n in terms]


def _feature_kernels(ppd: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1D kernels (smooth, edge, point): a 2D detector along x is derivative(x) ⊗ smooth(y),
    its positive weights summing to 1 and its negative ones to -1."""
    sd = _feature_sd(ppd)
    r = int(math.ceil(3.0 * sd))
    x = np.arange(-r, r + 1, dtype=np.float64)
    g = np.exp(-x * x / (2.0 * sd * sd))
    out = [g / g.sum()]
    for h in (-x * g, (x * x / (sd * sd) - 1.0) * g):
        pos, neg = h[h > 0].sum(), -h[h < 0].sum()
        out.append(np.where(h > 0, h / pos, h / neg))
    return out[0], out[1], out[2]


def _filter(img: np.ndarray, kernel: np.ndarray, axis: int, pad: int) -> np.ndarray:
    """`img` (.., H, W) convolved along `axis` (-2 rows, -1 columns) with `kernel`, where
    `img` carries `pad` >= radius extra samples on both sides of that axis (they are used,
    not returned)."""
    r = len(kernel) // 2
    n = img.shape[axis] - 2 * pad
    out = np.zeros(img.shape[:axis] + (n,) + img.shape[axis + 1:] if axis == -2 else
                   img.shape[:-1] + (n,), np.float32)
    for k, w in enumerate(kernel.astype(np.float32)):
        start = pad - r + k
        piece = img[..., start:start + n, :] if axis == -2 else img[..., start:start + n]
        out += w * piece
    return out


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c > 0.04045, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4, c / 12.92)


def _ycxcz(rgb8: np.ndarray) -> np.ndarray:
    """8-bit sRGB (H, W, 3) to YCxCz (3, H, W) float32."""
    lin = _srgb_to_linear(rgb8.astype(np.float32) / np.float32(255.0))
    xyz = (lin @ (RGB_TO_XYZ.T / WHITE).astype(np.float32)).transpose(2, 0, 1)
    return np.stack([116.0 * xyz[1] - 16.0, 500.0 * (xyz[0] - xyz[1]), 200.0 * (xyz[1] - xyz[2])])


def _lab_hunt(ycxcz: np.ndarray) -> np.ndarray:
    """Filtered YCxCz (3, H, W) to linear RGB clamped to [0, 1], then Hunt-adjusted L*a*b*."""
    y = (ycxcz[0] + 16.0) / 116.0
    xyz = np.stack([y + ycxcz[1] / 500.0, y, y - ycxcz[2] / 200.0])
    m = (XYZ_TO_RGB * WHITE).astype(np.float32)
    rgb = np.clip(np.einsum("ij,jhw->ihw", m, xyz), 0.0, 1.0)
    return _hunt(np.einsum("ij,jhw->ihw", (RGB_TO_XYZ / WHITE[:, None]).astype(np.float32), rgb))


def _hunt(xyz_n: np.ndarray) -> np.ndarray:
    """White-normalised XYZ (3, ...) to Hunt-adjusted L*a*b* (L, 0.01 L a*, 0.01 L b*)."""
    d = 6.0 / 29.0
    f = np.where(xyz_n > d ** 3, np.cbrt(np.maximum(xyz_n, d ** 3)), xyz_n / (3 * d * d) + 4.0 / 29.0)
    lum = 116.0 * f[1] - 16.0
    return np.stack([lum, 0.01 * lum * 500.0 * (f[0] - f[1]), 0.01 * lum * 200.0 * (f[1] - f[2])])


def _cmax() -> float:
    """The greatest colour distance, green against blue, raised to QC."""
    green, blue = (_hunt((RGB_TO_XYZ @ c) / WHITE) for c in np.eye(3)[1:])
    return float((abs(green[0] - blue[0]) + math.hypot(green[1] - blue[1], green[2] - blue[2])) ** QC)


CMAX = _cmax()


class FlipReference:
    """A reference image's half of ꟻLIP: its filtered colour and feature magnitudes, over
    `region` (rows, columns: where candidates are expected to differ from it, with room for
    the filters; None: the whole image). A candidate differing outside it widens it to the
    whole image first, so every map is exact."""

    def __init__(self, reference: np.ndarray, ppd: float = PPD,
                 region: tuple[slice, slice] | None = None) -> None:
        """`reference`: (H, W, 3) uint8 sRGB."""
        self.image, self.ppd = reference, ppd
        self.radius = reach(ppd)
        self._csf = {c: _csf_terms(c, ppd) for c in CSF}
        self._features = _feature_kernels(ppd)
        self._cover(region or (slice(0, reference.shape[0]), slice(0, reference.shape[1])))

    def _cover(self, region: tuple[slice, slice]) -> None:
        self.region = region
        self._lab, self._edges, self._points = self._side(self.image, region)

    def _held(self, region: tuple[slice, slice]) -> tuple[slice, slice]:
        """`region` in the coordinates of the held maps (widened to the whole image if it
        reaches outside them)."""
        (r, c), (hr, hc) = region, self.region
        if not (hr.start <= r.start and r.stop <= hr.stop and hc.start <= c.start and c.stop <= hc.stop):
            self._cover((slice(0, self.image.shape[0]), slice(0, self.image.shape[1])))
            hr, hc = self.region
        return (slice(r.start - hr.start, r.stop - hr.start), slice(c.start - hc.start, c.stop - hc.start))

    def _side(self, image: np.ndarray, region: tuple[slice, slice]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One image's filtered Hunt L*a*b* (3, h, w) and edge and point magnitudes over
        `region`, from its pixels there and `radius` around (replicated at the borders)."""
        rows, cols, p = region[0], region[1], self.radius
        h, w = image.shape[:2]
        ri = np.clip(np.arange(rows.start - p, rows.stop + p), 0, h - 1)
        ci = np.clip(np.arange(cols.start - p, cols.stop + p), 0, w - 1)
        opp = _ycxcz(image[ri][:, ci])
        filtered = np.empty((3, rows.stop - rows.start, cols.stop - cols.start), np.float32)
        for i, channel in enumerate(CSF):
            acc = 0.0
            for weight, n in self._csf[channel]:
                acc = acc + weight * _filter(_filter(opp[i], n, -1, p), n, -2, p)
            filtered[i] = acc
        lum = (opp[0] + 16.0) / 116.0
        smooth, edge, point = self._features
        # a detector along x is derivative(x) ⊗ smooth(y); along y, smooth(x) ⊗ derivative(y)
        cols = {k: _filter(lum, kernel, -1, p) for k, kernel in
                (("s", smooth), ("e", edge), ("p", point))}
        edges = np.hypot(_filter(cols["e"], smooth, -2, p), _filter(cols["s"], edge, -2, p))
        points = np.hypot(_filter(cols["p"], smooth, -2, p), _filter(cols["s"], point, -2, p))
        return _lab_hunt(filtered), edges, points

    def error_map(self, test: np.ndarray) -> np.ndarray:
        """ꟻLIP of `test` (H, W, 3 uint8, the reference's size) against the reference:
        (H, W) float32, 0 wherever the images agree further than the filters reach."""
        out = np.zeros(test.shape[:2], np.float32)
        region = differing_region(self.image, test, self.radius + 1)
        if region is not None:
            out[region] = self._compare(test, region)
        return out

    def _compare(self, test: np.ndarray, region: tuple[slice, slice]) -> np.ndarray:
        lab, edges, points = self._side(test, region)
        held = self._held(region)
        ref_lab = self._lab[:, held[0], held[1]]
        d = ref_lab - lab
        hyab = np.abs(d[0]) + np.hypot(d[1], d[2])
        colour = hyab ** QC
        pcc = PC * CMAX
        colour = np.where(colour < pcc, (PT / pcc) * colour,
                          PT + (colour - pcc) / (CMAX - pcc) * (1.0 - PT))
        feature = np.maximum(np.abs(self._edges[held] - edges), np.abs(self._points[held] - points))
        feature = (feature / math.sqrt(2.0)) ** QF
        return (colour ** (1.0 - feature)).astype(np.float32)


def differing_region(reference: np.ndarray, test: np.ndarray, margin: int
                     ) -> tuple[slice, slice] | None:
    """The rows and columns holding every pixel where the images differ, `margin` wider
    on each side within the image; None where they are equal."""
    differ = np.any(reference != test, axis=-1)
    rows, cols = np.nonzero(differ.any(axis=1))[0], np.nonzero(differ.any(axis=0))[0]
    if len(rows) == 0:
        return None
    h, w = differ.shape
    return (slice(max(int(rows[0]) - margin, 0), min(int(rows[-1]) + margin + 1, h)),
            slice(max(int(cols[0]) - margin, 0), min(int(cols[-1]) + margin + 1, w)))
