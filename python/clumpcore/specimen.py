"""Virtual soil specimens: sizes from a PSD, shapes from an (R, S) distribution, clumps from the
library scaled to their sizes (the paper's steps 1-3)."""
from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._io import atomic_h5, check_attrs, open_h5, seal_attrs, seeded
from .image import EDGE_MARGIN, read_grains
from .psd import RosinRammler, TabulatedPSD, fractions
from .sampling import ShapeDistribution, draw_locations
from .shape import measure_many
from .soils import PRESETS, preset

__all__ = ["Specimen", "make_specimen", "PRESETS", "preset", "compare", "GrainSoil", "from_grains"]

MAX_PARTICLES = 1_000_000


@dataclass
class Specimen:
    """Particles of a virtual specimen (lengths in mm)."""

    key_loc: np.ndarray         # (N, 3) library key parts RL, SL, id per particle (-1: a disc)
    d: np.ndarray               # assigned size (mm)
    R: np.ndarray
    S: np.ndarray
    circles: np.ndarray         # (m, 3) all circles, particle frame (centroid at 0), mm
    offset: np.ndarray          # particle k owns circles offset[k]:offset[k+1]
    area: np.ndarray            # clump (union) area per particle, mm^2
    polar: np.ndarray           # polar second moment of area per particle, mm^4
    thickness_mm: float = 1.0
    info: dict = field(default_factory=dict)

    @property
    def N(self) -> int:
        return len(self.d)

    @property
    def keys(self) -> list:
        """Library key "RL_SL_id" per particle ("disc" for discs)."""
        return ["disc" if a < 0 else f"{a}_{b}_{c}" for a, b, c in self.key_loc]

    def mass(self, density_kg_m3: float) -> np.ndarray:
        """kg per particle."""
        return self.area * self.thickness_mm * 1e-9 * density_kg_m3

    def save(self, path) -> None:
        """HDF5, written to a temporary file and renamed into place."""
        with atomic_h5(path) as f:
            f.attrs["format"] = "clumpcore-specimen"
            f.attrs["format_version"] = 1
            f.attrs["thickness_mm"] = self.thickness_mm

            f.attrs["info"] = json.dumps(self.info, sort_keys=True, default=str)
            for name in ("key_loc", "d", "R", "S", "circles", "offset", "area", "polar"):
                f.create_dataset(name, data=getattr(self, name), compression="gzip", fletcher32=True)
            seal_attrs(f)

    @classmethod
    def load(cls, path) -> "Specimen":
        f = open_h5(path, "specimen")
        try:
            return cls._load(f, path)
        except ValueError as e:
            if str(e).startswith(str(path)):
                raise
            raise ValueError(f"{path}: corrupt specimen file ({e})") from None     # h5py's own
        except (OSError, KeyError, RuntimeError, TypeError, AttributeError) as e:
            raise ValueError(f"{path}: corrupt specimen file ({e})") from None

    @classmethod
    def _load(cls, f, path) -> "Specimen":
        with f:
            if f.attrs.get("format") != "clumpcore-specimen":
                raise ValueError(f"{path}: not a clumpcore specimen file")
            ver = f.attrs.get("format_version")
            if not (isinstance(ver, (int, np.integer)) and int(ver) == 1):
                raise ValueError(f"{path}: specimen format_version {getattr(ver, 'item', lambda: ver)()!r}: "
                                 f"this clumpcore reads version 1")
            check_attrs(f, path, "specimen")
            try:
                arrays = {n: f[n][()] for n in ("key_loc", "d", "R", "S", "circles", "offset", "area", "polar")}
                t = float(f.attrs["thickness_mm"])
                info = json.loads(f.attrs["info"])
                if not isinstance(info, dict):
                    raise ValueError("attribute 'info' is not a JSON table")
            except (KeyError, OSError, ValueError, TypeError, RecursionError, RuntimeError, AttributeError) as e:
                raise ValueError(f"{path}: corrupt specimen file ({e})") from None
        _check_specimen_arrays(arrays, t, path)
        return cls(**arrays, thickness_mm=t, info=info)


def _check_specimen_arrays(a: dict, thickness: float, path) -> None:
    """Shapes and values every user of a Specimen relies on; a ValueError naming the problem."""
    n = len(a["d"])
    bad = None
    if a["key_loc"].shape != (n, 3):
        bad = f"key_loc has shape {a['key_loc'].shape}, expected ({n}, 3)"
    elif any(a[k].shape != (n,) for k in ("R", "S", "area", "polar")):
        bad = "per-particle tables (d, R, S, area, polar) differ in length"
    elif a["circles"].ndim != 2 or a["circles"].shape[1] != 3:
        bad = f"circles must be m x 3, got {a['circles'].shape}"
    elif a["offset"].shape != (n + 1,):
        bad = f"offset has {a['offset'].shape[0] if a['offset'].ndim else 0} entries for {n} particles (truncated?)"
    elif n and (a["offset"][0] != 0 or a["offset"][-1] != len(a["circles"]) or (np.diff(a["offset"]) < 1).any()):
        bad = "offset must rise from 0 to the number of circles, at least one circle per particle"
    elif not (np.isfinite(a["circles"]).all() and (a["circles"][:, 2] > 0).all()):
        bad = "circles must be finite with radii > 0"
    elif not ((a["d"] > 0).all() and (a["area"] > 0).all() and (a["polar"] > 0).all()
              and np.isfinite(a["d"]).all()):
        bad = "sizes, areas and polar moments must be finite and > 0"
    elif not (0 < thickness <= 1e4 and math.isfinite(thickness)):
        bad = f"thickness must be in (0, 10000] mm, got {thickness}"
    elif n == 0:
        bad = "it holds no particle"
    elif not (np.isfinite(a["R"]).all() and np.isfinite(a["S"]).all() and (a["R"] >= 0).all() and (a["R"] <= 1).all()
              and (a["S"] > 0).all() and (a["S"] <= 1).all()):
        k = int(np.flatnonzero(~((a["R"] >= 0) & (a["R"] <= 1) & (a["S"] > 0) & (a["S"] <= 1)))[0])
        bad = f"particle {k}: R = {a['R'][k]!r}, S = {a['S'][k]!r} (R must lie in [0, 1], S in (0, 1])"
    elif not (((a["key_loc"][:, :2] >= 0) & (a["key_loc"][:, :2] <= 100)).all(axis=1) & (a["key_loc"][:, 2] >= 0)
              | (a["key_loc"] == -1).all(axis=1)).all():
        bad = "key_loc (RL, SL, id) must hold map levels 0..100 and ids >= 0 (or -1, -1, -1: a disc)"
    else:
        # each particle's circles must be of its size: the union's area and reach against d
        off, c = a["offset"], a["circles"]
        reach = np.maximum.reduceat(np.hypot(c[:, 0], c[:, 1]) + c[:, 2], off[:-1])
        fill = a["area"] / (np.pi / 4 * a["d"] ** 2)
        k = np.flatnonzero((reach < 0.25 * a["d"]) | (reach > 3.0 * a["d"]) | (fill < 0.2) | (fill > 1.5))
        if len(k):
            i = int(k[0])
            bad = (f"particle {i}: d = {a['d'][i]:.4g} mm does not fit its circles (reach {reach[i]:.4g} mm, "
                   f"area {a['area'][i]:.4g} mm^2); {len(k)} particles so")
    if bad:
        raise ValueError(f"{path}: corrupt specimen file: {bad}")


def make_specimen(lib, psd, shape: ShapeDistribution | None, vessel_mm=(100.0, 48.0),
                  porosity: float = 0.2, thickness_mm: float = 1.0, k: int = 200,
                  d_cut_mm: float | None = None, seed: int = 0, empty: str = "nearest",
                  max_particles: int = MAX_PARTICLES, warn_shift: float = 0.02,
                  small_ar: float | None = None, small_d_mm: float = 0.0,
                  disc_rs: float | None = None) -> Specimen:
    """Sizes from ``psd`` (equal volume fractions, counts for the vessel), shapes drawn from
    ``shape`` over the locations ``lib`` occupies, a clump uniformly among those stored at each
    drawn location, each scaled to a size assigned at random. ``shape=None`` makes discs (glass
    beads: no library needed). Reproducible from ``seed``.

    Modelling only what the scene needs (both off by default; see ``simplify_clumps``):
    ``small_ar``: particles smaller than ``small_d_mm`` keep only the circles that reach this
    area ratio (their corner circles and the first of the clump's own greedy circles);
    ``disc_rs``: grains whose R and S are both at least this become one disc of the clump's
    area (mass and size kept)."""
    w, h = (float(v) for v in vessel_mm)
    if not (w > 0 and h > 0):
        raise ValueError(f"vessel size must be > 0 mm, got {vessel_mm}")
    fr = fractions(psd, w * h * thickness_mm, porosity, k, thickness_mm, d_cut_mm)
    n_total = int(fr.count.sum())
    if n_total == 0:
        raise ValueError(f"a {w:g} x {h:g} mm vessel at porosity {porosity:g} holds no particle of this size "
                         f"curve (the smallest fraction is {fr.size_mm[0]:.3g} mm): enlarge the vessel")
    if n_total > max_particles:
        raise ValueError(f"the specimen would have {n_total:,} particles (about {n_total * 1.3e-6:,.1f} GB), above "
                         f"max_particles = {max_particles:,}: shrink the vessel, coarsen the sizes, or raise the limit")
    rng = seeded(seed)
    d = np.repeat(fr.size_mm, fr.count)
    rng.shuffle(d)
    n = len(d)
    info = {"N": n, "fractions": k, "rule": fr.rule, "dropped_fines_fraction": fr.dropped_fraction,
            "leftover_fraction": fr.leftover_fraction,
            "vessel_mm": [w, h], "porosity": porosity, "seed": seed}
    if shape is None:
        circles = np.column_stack([np.zeros(n), np.zeros(n), d / 2])
        off = np.arange(n + 1)
        area = math.pi / 4 * d ** 2
        return Specimen(np.full((n, 3), -1, np.int32), d, np.ones(n), np.ones(n), circles, off,
                        area, area * d ** 2 / 8, thickness_mm, info | {"shape": "discs"})
    dr = draw_locations(lib.counts(), shape, n, rng, empty)
    if dr.mean_shift > warn_shift:
        warnings.warn(f"the library is sparse for this shape distribution: {100 * dr.empty_mass:.0f} % of its "
                      f"probability lies on empty locations and moved on average {dr.mean_shift:.3f} (R, S) to "
                      "the nearest clumps; extend the library (clumpcore library extend)", stacklevel=2)
    cnt = lib.counts()[dr.rl, dr.sl]
    start = lib.first_record(dr.rl, dr.sl)
    pick = start + rng.integers(0, cnt)                 # uniform among the clumps stored there
    xy, r, corner_all, offs = lib.load_geometry()
    n_c = offs[pick + 1] - offs[pick]
    off = np.concatenate([[0], np.cumsum(n_c)])
    idx = np.repeat(offs[pick] - off[:-1], n_c) + np.arange(off[-1])
    scale = np.repeat(d, n_c)
    circles = np.column_stack([xy[idx] * scale[:, None], r[idx] * scale])
    clump_area = lib.column("clump_area")[pick] * d ** 2
    polar = lib.column("inertia")[pick] * d ** 4
    keys = np.stack([lib.RL[pick], lib.SL[pick], lib.id[pick]], 1).astype(np.int32)
    if small_ar is not None or disc_rs is not None:
        is_corner = corner_all[idx]
        circles, off, clump_area, polar, simp = simplify_clumps(
            circles, off, is_corner, d, lib.R[pick], lib.S[pick], clump_area, polar,
            small_ar=small_ar, small_d_mm=small_d_mm, disc_rs=disc_rs)
        info["simplified"] = simp
    info |= {"empty_mass": dr.empty_mass, "empty_policy": dr.policy, "mean_shift": dr.mean_shift,
             "shape": {"mean": list(shape.mean), "cov": [list(c) for c in shape.cov]} if shape.samples is None
             else "empirical"}
    return Specimen(keys, d, lib.R[pick], lib.S[pick], circles, off, clump_area, polar, thickness_mm, info)


def simplify_clumps(circles, off, is_corner, d, R, S, area, polar, small_ar=None, small_d_mm=0.0,
                    disc_rs=None):
    """Fewer circles where the scene does not need them; returns (circles, offset, area, polar,
    info) with every changed particle re-centred on its new union's centroid and its area and
    polar moment exact (``union_properties``).

    * ``small_ar`` (in (0, 1]) for particles with ``d < small_d_mm``: a library clump lists its
      corner circles first, then the rest in the greedy order the clump was built in (largest
      gain first), so its shortest prefix whose union reaches ``small_ar`` of the grain's area
      (π d²/4) is the clump the same algorithm makes at that AR, near enough (its last circle
      may differ). The prefix keeps every corner circle and at least one other, and grows until
      its circles form one connected union: corner circles never float free of the body.
    * ``disc_rs``: particles whose grain R and S are both >= it become one disc of the clump's
      union area, centred on its centroid.

    ``info``: how many particles changed each way and the circle counts before and after."""
    if small_ar is not None and not (0 < small_ar <= 1):
        raise ValueError(f"small_ar must be in (0, 1], got {small_ar}")
    if disc_rs is not None and not (0 < disc_rs <= 1):
        raise ValueError(f"disc_rs must be in (0, 1], got {disc_rs}")
    if not (small_d_mm >= 0 and math.isfinite(small_d_mm)):
        raise ValueError(f"small_d_mm must be >= 0, got {small_d_mm}")
    n = len(d)
    area, polar = np.array(area, float), np.array(polar, float)
    parts = [circles[off[i]:off[i + 1]] for i in range(n)]
    n_disc = n_small = 0

    def connected(c):
        if len(c) < 2:
            return True
        dd = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
        link = dd < (c[:, None, 2] + c[None, :, 2])
        seen = np.zeros(len(c), bool)
        seen[0] = True
        while True:
            grow = seen | link[seen].any(axis=0)
            if (grow == seen).all():
                return bool(seen.all())
            seen = grow

    def recentre(i, c):
        a, cx, cy, j = _core.union_properties(c)
        parts[i] = c - np.array([cx, cy, 0.0])
        area[i], polar[i] = a, j

    for i in range(n):
        c = parts[i]
        if len(c) <= 1:
            continue
        if disc_rs is not None and R[i] >= disc_rs and S[i] >= disc_rs:
            r = math.sqrt(area[i] / math.pi)
            parts[i] = np.array([[0.0, 0.0, r]])
            polar[i] = 0.5 * math.pi * r ** 4
            n_disc += 1
            continue
        if small_ar is not None and d[i] < small_d_mm:
            target = small_ar * math.pi / 4 * d[i] ** 2
            nc = int(np.count_nonzero(is_corner[off[i]:off[i + 1]]))
            lo = min(len(c), nc + 1)            # every corner and one more circle at least
            if _core.union_properties(c[:lo])[0] < target:
                hi = len(c)                      # the shortest prefix reaching the target
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if _core.union_properties(c[:mid])[0] >= target:
                        hi = mid
                    else:
                        lo = mid
                k = hi
            else:
                k = lo
            while k < len(c) and not connected(c[:k]):
                k += 1
            if k < len(c):
                recentre(i, c[:k])
                n_small += 1
    m0 = len(circles)
    counts = np.array([len(p) for p in parts])
    off2 = np.concatenate([[0], np.cumsum(counts)]).astype(off.dtype)
    out = np.concatenate(parts) if n else circles[:0]
    info = {"discs": n_disc, "reduced_small": n_small, "small_ar": small_ar, "small_d_mm": small_d_mm,
            "disc_rs": disc_rs, "circles_before": int(m0), "circles_after": int(len(out))}
    return out, off2, area, polar, info


def _ks(sample, cdf) -> float:
    x = np.sort(np.asarray(sample, float))
    n = len(x)
    F = cdf(x)
    return float(max((np.arange(1, n + 1) / n - F).max(), (F - np.arange(n) / n).max()))


def compare(spec: Specimen, psd, shape: ShapeDistribution | None) -> dict:
    """Kolmogorov-Smirnov distances of the specimen against its targets: size by volume (vs
    the PSD), R and S by number (vs the target marginals, on the 0.01 grid of the library)."""
    out = {}
    order = np.argsort(spec.d)
    vol = np.cumsum(spec.area[order]) / spec.area.sum()
    ds = spec.d[order]
    F = np.asarray(psd.cdf(ds))
    lo = float(psd.cdf(ds[0]))   # compare over the modelled part of the curve
    F = (F - lo) / (1 - lo) if lo < 1 else F
    out["ks_size_by_volume"] = float(np.abs(vol - F).max())
    if shape is not None:
        w = shape.grid_weights()
        for name, axis, vals in (("R", 1, spec.R), ("S", 0, spec.S)):
            marg = np.cumsum(w.sum(axis=axis))
            cdf = lambda x, m=marg: m[np.clip(np.floor(100 * np.asarray(x) + 0.5).astype(int), 0, 100)]  # noqa: E731
            out[f"ks_{name}_by_number"] = _ks(vals, cdf)
    return out


@dataclass
class GrainSoil:
    """A soil described by measured grains: its size curve, its (R, S) distribution and what
    went into them (``from_grains``)."""

    psd: object                 # RosinRammler (fitted) or TabulatedPSD (measured)
    shape: ShapeDistribution
    d_mm: np.ndarray            # equal-area diameter of every measured grain
    R: np.ndarray               # NaN where no corner could be fitted
    S: np.ndarray
    report: dict


def from_grains(paths, pixel_size_mm: float, psd: str = "fit", shape: str = "gaussian",
                kind: str = "auto", min_area: float = 100.0, threads: int = 0,
                progress: bool | None = None, edge_margin: int = EDGE_MARGIN, pattern: str | None = None) -> GrainSoil:
    """Measure the grains in ``paths`` (images, GeoJSON, folders) and turn them into a soil.

    Sizes: d = 2 sqrt(A/pi) in mm (``pixel_size_mm`` per pixel). A 2-D specimen's "volume" is
    area, so the size curve weights each grain by its area (d^2), the 2-D counterpart of a sieve's
    mass: ``psd="fit"`` fits Rosin-Rammler to that curve, ``psd="measured"`` uses the curve itself
    (TabulatedPSD through each grain's cumulative share, closed at the largest grain).
    Shapes: ``shape="gaussian"`` fits the 2-D Gaussian of (R, S) (the paper's Step 2),
    ``"empirical"`` samples the measured pairs. Grains whose R is undefined count for the size
    curve but not for the shape distribution (reported)."""
    if not (isinstance(pixel_size_mm, (int, float)) and math.isfinite(pixel_size_mm) and pixel_size_mm > 0):
        raise ValueError(f"pixel size must be > 0 mm, got {pixel_size_mm}")
    if psd not in ("fit", "measured"):
        raise ValueError(f"psd must be 'fit' or 'measured', got {psd!r}")
    if shape not in ("gaussian", "empirical"):
        raise ValueError(f"shape must be 'gaussian' or 'empirical', got {shape!r}")
    gs = read_grains(paths, kind=kind, min_area=min_area, edge_margin=edge_margin, pattern=pattern)
    if not gs.grains:
        raise ValueError("no measurable grain in the input" + (
            f" ({len(gs.skipped)} skipped; first: {gs.skipped[0][2]})" if gs.skipped else ""))
    ms, errors = measure_many(gs.grains, threads=threads, progress=progress, warn_resolution=False)
    good = [m for m in ms if m is not None]
    if len(good) < 3:
        raise ValueError(f"only {len(good)} grains could be measured; need at least 3 for a size curve")
    d = np.array([m.d for m in good]) * pixel_size_mm
    R = np.array([m.R for m in good])
    S = np.array([m.S for m in good])
    order = np.argsort(d)
    ds = d[order]
    w = ds ** 2
    # cumulative share by area at each grain, centred on the grain (Hazen's plotting position)
    V = (np.cumsum(w) - 0.5 * w) / w.sum()
    if psd == "fit":
        curve = RosinRammler.fit(ds, 100 * V)
    else:
        u, idx = np.unique(ds, return_index=True)
        Vu = np.append(V[idx][:-1], 1.0) if len(u) > 1 else np.array([1.0])
        Vu = np.maximum.accumulate(Vu)
        curve = TabulatedPSD(tuple(u), tuple(Vu), float(u[0] * 0.9))
    ok = np.isfinite(R)
    if ok.sum() < 3:
        raise ValueError(f"only {int(ok.sum())} grains have a defined roundness; need at least 3")
    dist = (ShapeDistribution.fit(R[ok], S[ok]) if shape == "gaussian"
            else ShapeDistribution.empirical(R[ok], S[ok]))
    report = {"grains_read": len(gs.grains), "skipped": len(gs.skipped), "failed": len(errors),
              "measured": len(good), "R_undefined": int((~ok).sum()),
              "R_unreliable": int(sum(not m.R_reliable for m in good)), "pixel_size_mm": pixel_size_mm,
              "d_px_range": [float(d.min() / pixel_size_mm), float(d.max() / pixel_size_mm)],
              "d_mm_range": [float(d.min()), float(d.max())], "size_weighting": "area (d^2)",
              "psd": psd, "shape": shape, "R_mean": float(np.mean(R[ok])), "S_mean": float(np.mean(S[ok]))}
    if psd == "fit":
        report.update(D=curve.D, lam=curve.lam, r2=curve.r2, rmse=curve.rmse, D50=curve.D50, Cu=curve.Cu)
    if shape == "gaussian":
        report.update(mean=list(dist.mean), cov=[list(c) for c in dist.cov])
    return GrainSoil(curve, dist, d, R, S, report)
