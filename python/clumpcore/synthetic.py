"""Analytic and synthetic grain shapes, as exact outlines and as rasterised binary images.

Every shape here has known geometry, so tests and benchmarks can compare measurements with
exact values: a disc (R = S = 1), an ellipse (S = b/a), and rounded polygons (a convex polygon
grown by a disc of radius ``rc``: every corner then has radius ``rc`` and Wadell roundness is
exactly ``rc / r_ins``).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from . import _core
from ._io import seeded

__all__ = [
    "AnalyticShape", "disc", "ellipse", "rounded_polygon", "rounded_rectangle", "rectangle_with_corners",
    "rasterize", "smooth_noise", "example_grains", "GrainSpec", "random_specs", "aimed_specs",
]


@dataclass(frozen=True)
class AnalyticShape:
    """A shape with exact reference values. ``sdf(x, y)`` is negative inside."""

    name: str
    sdf: object
    extent: float          # radius of a disc about the origin that contains the shape
    R: float               # exact Wadell roundness
    S: float               # exact Krumbein-Sloss sphericity (min-area rectangle)
    r_ins: float           # exact maximum inscribed radius
    area: float            # exact area

    def outline(self, n: int = 2000) -> np.ndarray:
        """Dense outline (n points, positive orientation) by bisection along rays."""
        ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        lo = np.zeros(n)
        hi = np.full(n, self.extent * 1.01)
        for _ in range(60):  # star-shaped about the origin: bisection on each ray
            mid = 0.5 * (lo + hi)
            inside = self.sdf(mid * d[:, 0], mid * d[:, 1]) < 0
            lo = np.where(inside, mid, lo)
            hi = np.where(inside, hi, mid)
        return d * lo[:, None]


def disc(r: float = 1.0) -> AnalyticShape:
    return AnalyticShape("disc", lambda x, y: np.hypot(x, y) - r, r, 1.0, 1.0, r, np.pi * r * r)


def ellipse(a: float = 1.0, b: float = 0.5) -> AnalyticShape:
    if b > a:
        a, b = b, a

    def sdf(x, y):  # not a true distance, but its sign is exact
        return np.hypot(x / a, y / b) - 1.0

    # Wadell roundness of an ellipse is not a closed form; R is left as NaN
    return AnalyticShape(f"ellipse {b / a:.2f}", sdf, a, float("nan"), b / a, b, np.pi * a * b)


def _convex_polygon_sdf(verts: np.ndarray):
    """Signed distance to a convex polygon given counter-clockwise."""
    edges = np.roll(verts, -1, axis=0) - verts

    def sdf(x, y):
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        p = np.stack([x, y], axis=-1)[..., None, :]           # (..., 1, 2)
        v = p - verts                                          # (..., n, 2)
        t = np.clip((v * edges).sum(-1) / (edges * edges).sum(-1), 0, 1)
        dist = np.linalg.norm(v - t[..., None] * edges, axis=-1).min(-1)
        side = edges[:, 0] * v[..., 1] - edges[:, 1] * v[..., 0]
        inside = (side >= 0).all(-1)
        return np.where(inside, -dist, dist)

    return sdf


def rounded_polygon(n: int = 4, apothem: float = 1.0, rc: float = 0.3,
                    angle: float = 0.0) -> AnalyticShape:
    """Regular n-gon with the given apothem (core), grown by a disc of radius rc."""
    if n < 3:
        raise ValueError(f"a regular polygon needs n >= 3 sides, got {n}")
    circ = apothem / np.cos(np.pi / n)
    th = angle + np.pi / n + 2 * np.pi * np.arange(n) / n
    verts = np.stack([circ * np.cos(th), circ * np.sin(th)], axis=1)
    core = _convex_polygon_sdf(verts)
    r_ins = apothem + rc
    side = 2 * apothem * np.tan(np.pi / n)
    area = n * side * apothem / 2 + n * side * rc + np.pi * rc * rc
    # sphericity of a rounded regular polygon: width / length of its min-area rectangle
    # (computed numerically from a dense outline: no simple closed form for odd n)
    shp = AnalyticShape(f"rounded {n}-gon", lambda x, y: core(x, y) - rc, circ + rc,
                        rc / r_ins, float("nan"), r_ins, area)
    return shp


def rounded_rectangle(hx: float = 1.0, hy: float = 0.5, rc: float = 0.2,
                      angle: float = 0.0) -> AnalyticShape:
    """Rectangle with core half-sides hx >= hy grown by a disc of radius rc, rotated."""
    if hy > hx:
        hx, hy = hy, hx
    c, s = np.cos(angle), np.sin(angle)
    verts = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]], float)
    verts = verts @ np.array([[c, s], [-s, c]])
    core = _convex_polygon_sdf(verts)
    area = 4 * hx * hy + 4 * (hx + hy) * rc + np.pi * rc * rc
    return AnalyticShape(f"rounded rectangle {hy / hx:.2f}", lambda x, y: core(x, y) - rc,
                         np.hypot(hx, hy) + rc, rc / (hy + rc), (hy + rc) / (hx + rc),
                         hy + rc, area)


def rectangle_with_corners(hx: float = 1.0, hy: float = 0.5, radii=(0.1, 0.2, 0.3, 0.4),
                           angle: float = 0.0) -> AnalyticShape:
    """Rectangle of half-sides hx >= hy whose four corners are rounded with their own radii
    (counter-clockwise from the +x, +y corner; 0 leaves a corner sharp; each at most hy).
    Wadell's R is exact: mean(radii) / hy, with the inscribed circle of radius hy; S = hy / hx.
    Unlike the grown polygons, the corners differ, so a corner weighting that favours sharp or
    blunt corners shows here and cancels there."""
    radii = [float(r) for r in radii]
    if hy > hx:
        hx, hy = hy, hx
    if len(radii) != 4 or not all(0 <= r <= hy for r in radii):
        raise ValueError(f"radii must be 4 values in [0, hy = {hy}], got {radii}")
    c, s = np.cos(angle), np.sin(angle)

    def rounded_box(u, v, r):  # distance to the rectangle with every corner of radius r
        qx, qy = np.abs(u) - (hx - r), np.abs(v) - (hy - r)
        return np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0) - r

    def sdf(x, y):
        # each quadrant of the shape is that quadrant of the box with all corners of its own
        # radius, so the value there is that box's distance: exact in sign, and a distance
        # near the boundary (the rounded quadrants meet on flat sides, where the boxes agree)
        u, v = c * x + s * y, -s * x + c * y
        q = np.where(u >= 0, np.where(v >= 0, 0, 3), np.where(v >= 0, 1, 2))
        return rounded_box(u, v, np.asarray(radii)[q])

    area = 4 * hx * hy - (1 - np.pi / 4) * sum(r * r for r in radii)
    return AnalyticShape("rectangle with corners " + "/".join(f"{r / hy:.2f}" for r in radii), sdf,
                         np.hypot(hx, hy), float(np.mean(radii)) / hy, hy / hx, hy, area)


def smooth_noise(shape, corr_px: float, seed: int = 0) -> np.ndarray:
    """A smooth Gaussian random field on a pixel grid of the given shape, of unit standard
    deviation, with covariance exp(-r^2 / (2 corr_px^2)) (white noise blurred by a Gaussian of
    sigma corr_px / sqrt(2)). Reproducible from ``seed``."""
    if not corr_px > 0:
        raise ValueError(f"noise correlation length must be > 0 px, got {corr_px}")
    rng = seeded(seed)
    pad = int(np.ceil(4 * corr_px))                          # keep the border's blur out of the field
    w = rng.standard_normal((shape[0] + 2 * pad, shape[1] + 2 * pad))
    g = cv2.GaussianBlur(w, (0, 0), corr_px / np.sqrt(2), borderType=cv2.BORDER_REFLECT)
    g = g[pad:pad + shape[0], pad:pad + shape[1]]
    return g / g.std()


def rasterize(shape: AnalyticShape, diameter_px: float, margin: int = 4,
              offset: tuple[float, float] = (0.0, 0.0), noise_px: float = 0.0,
              noise_corr_px: float = 4.0, seed: int = 0) -> np.ndarray:
    """Binary uint8 image (1 = grain) of the shape scaled so its equal-area diameter is
    ``diameter_px``; a pixel is set when its centre is inside. ``offset`` shifts the shape by
    a sub-pixel amount, so repeated rasterisations sample different pixel phases.

    ``noise_px`` > 0 imitates segmentation noise: the boundary is displaced along its normal by
    a smooth Gaussian random field (``smooth_noise``) of standard deviation ``noise_px`` pixels
    and correlation length ``noise_corr_px``, seeded by ``seed``."""
    if not noise_px >= 0:
        raise ValueError(f"noise amplitude must be >= 0 px, got {noise_px}")
    k = diameter_px / (2 * np.sqrt(shape.area / np.pi))      # pixels per shape unit
    half = int(np.ceil(shape.extent * k)) + margin + int(np.ceil(4 * noise_px))
    idx = np.arange(-half, half + 1, dtype=float)
    x, y = np.meshgrid(idx - offset[0], idx - offset[1])
    if noise_px > 0:
        # the level set sdf + noise * |grad sdf| = 0 is the boundary moved by the noise along its
        # normal whether or not the sdf is a true distance (the ellipse's is not)
        f = shape.sdf(x / k, -y / k) * k
        gy, gx = np.gradient(f)
        g = smooth_noise(x.shape, noise_corr_px, seed)
        return (f + noise_px * g * np.hypot(gx, gy) < 0).astype(np.uint8)
    img = np.zeros(x.shape, np.uint8)
    rows = max(1, 2_000_000 // x.shape[1])                   # bounded memory per block
    for r0 in range(0, x.shape[0], rows):
        img[r0:r0 + rows] = shape.sdf(x[r0:r0 + rows] / k, -y[r0:r0 + rows] / k) < 0
    return img


def example_grains():
    """The built-in example set: analytic shapes spanning round to angular, each with exact
    reference values. Returns a list of (AnalyticShape, diameter_px)."""
    return [
        (disc(), 200),
        (ellipse(1.0, 0.6), 220),
        (rounded_rectangle(1.0, 0.5, 0.25, angle=0.3), 240),
        (rounded_polygon(3, 1.0, 0.25, angle=0.2), 240),
        (rounded_polygon(5, 1.0, 0.6, angle=0.1), 200),
        (rounded_polygon(6, 1.0, 0.15), 260),
        (rounded_rectangle(1.0, 0.3, 0.08, angle=-0.5), 260),
        (rounded_polygon(4, 1.0, 1.0, angle=0.7), 200),
    ]


# ---------------------------------------------------------------------------------------------
# random realistic grains for libraries


@dataclass(frozen=True)
class GrainSpec:
    """Recipe of one synthetic grain: a random convex polygon (``n`` corners), stretched to the
    width/length ratio ``elongation``, its corners rounded by ``rounding`` (fraction of the
    inscribed radius: the angularity knob), and its outline perturbed by a random Fourier
    spectrum of relative amplitude ``roughness``. ``seed`` fixes every random choice."""

    seed: int
    n: int = 6
    elongation: float = 0.7
    rounding: float = 0.4
    roughness: float = 0.0
    diameter_px: int = 128

    def _parts(self):
        rng = np.random.default_rng(self.seed)
        # random convex core: n angles with jitter on the unit circle, stretched
        ang = np.sort((np.arange(self.n) + rng.uniform(0.15, 0.85, self.n)) * 2 * np.pi / self.n)
        core = np.stack([np.cos(ang), np.sin(ang) * self.elongation], 1)
        # the core's apothem sets the scale of the rounding radius: R ~ rc / (apothem + rc)
        edges = np.roll(core, -1, 0) - core
        nrm = np.stack([edges[:, 1], -edges[:, 0]], 1) / np.linalg.norm(edges, axis=1)[:, None]
        apothem = float(np.abs((core * nrm).sum(1)).min())
        f = min(max(self.rounding, 1e-3), 0.95)
        rc = apothem * f / (1 - f)
        k = np.arange(3, 40)
        amp = self.roughness * rng.normal(size=k.size) / k * (apothem + rc)   # 1/k spectrum
        ph = rng.uniform(0, 2 * np.pi, k.size)
        if not self.roughness:
            k, amp, ph = k[:0], amp[:0], ph[:0]
        return core, rc, k, amp, ph

    def mask(self) -> np.ndarray:
        """Binary image of the grain with equal-area diameter close to ``diameter_px``."""
        core, rc, k, amp, ph = self._parts()
        args = (np.ascontiguousarray(core), rc, k.tolist(), amp.tolist(), ph.tolist())
        # the area is not known in closed form: measure it on a coarse raster, then rasterise
        # at the scale that gives the requested equal-area diameter
        px0 = 24.0
        d0 = 2 * np.sqrt(_core.rasterize_grain(*args, px0).sum() / np.pi) / px0
        return _core.rasterize_grain(*args, self.diameter_px / d0)


def random_specs(n: int, seed: int = 0, target=None, diameter_px: int = 128) -> list:
    """``n`` grain recipes spread over the R-S map, reproducible from ``seed``. ``target``: an
    optional list of (R, S) locations to aim at (e.g. under-filled map cells); the recipe's
    knobs are set from them, but the measured R and S decide where a grain is filed."""
    rng = seeded(seed)
    out = []
    for i in range(n):
        if target is not None and len(target):
            R, S = target[i % len(target)]
            R = float(np.clip(R + rng.normal(0, 0.03), 0.05, 0.95))
            S = float(np.clip(S + rng.normal(0, 0.03), 0.15, 1.0))
        else:
            R, S = float(rng.uniform(0.08, 0.95)), float(rng.uniform(0.2, 1.0))
        out.append(GrainSpec(seed=int(rng.integers(0, 2**31 - 1)), n=int(rng.integers(3, 10)),
                             elongation=S, rounding=R, roughness=float(rng.choice([0.0, 0.005, 0.015])),
                             diameter_px=diameter_px))
    return out


def aimed_specs(targets, seed: int = 0, diameter_px: int = 128, jitter: float = 0.02) -> list:
    """One grain recipe per (R, S) in ``targets``, with knobs inverted for where the grain
    should land. With the inscribed radius 1, corners of radius R sit on a core of half-width
    1 - R and half-length 1/S - R, so the core's width/length ratio is e = (1 - R)/(1/S - R).
    (``random_specs`` sets e = S, which lands rounded elongated targets too round-ended: R 0.62,
    S 0.32 came out at S 0.50.) Reproducible from ``seed``; measured R and S still decide
    where each grain is filed."""
    rng = seeded(seed)
    out = []
    for R, S in targets:
        R = float(np.clip(R + rng.normal(0, jitter), 0.05, 0.95))
        S = float(np.clip(S + rng.normal(0, jitter), 0.1, 1.0))
        e = float(np.clip((1 - R) / (1 / S - R), 0.03, 1.0))
        out.append(GrainSpec(seed=int(rng.integers(0, 2**31 - 1)), n=int(rng.integers(3, 10)),
                             elongation=e, rounding=R, roughness=float(rng.choice([0.0, 0.005, 0.015])),
                             diameter_px=diameter_px))
    return out
