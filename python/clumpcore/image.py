"""Grain sources: binary/grey/colour images, label masks, GeoJSON polygons and folders.

Every grain becomes a :class:`Grain`: an outline polygon in pixel coordinates (x = column,
y = row, so y points down as in the image) with its provenance. Grains that cannot be measured
honestly (touching the image border, with holes, too small) are not returned; each one is
listed in ``GrainSet.skipped`` with the reason.
"""
from __future__ import annotations

import fnmatch
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
import numpy as np

from . import _core

__all__ = ["Grain", "GrainSet", "read_grains", "grains_from_mask", "mask_of_outline", "rotated_masks", "IMAGE_SUFFIXES"]

IMAGE_SUFFIXES = {".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg"}


@dataclass
class Grain:
    """One grain outline with where it came from."""

    outline: np.ndarray                 # (n, 2) float64, pixel coordinates
    source: str = ""                    # file the grain came from ("" when built in memory)
    label: int = 0                      # component label / feature index inside the source
    bbox: tuple = (0, 0, 0, 0)          # (x0, y0, width, height) in pixels
    area_px: float = 0.0                # pixel count (images) or polygon area (GeoJSON)
    lobes: int = 1                      # > 1: likely that many touching grains merged into one

    @property
    def key(self) -> str:
        return f"{os.path.basename(self.source)}#{self.label}"


@dataclass
class GrainSet:
    """Grains read from a source plus the ones that were rejected, with reasons."""

    grains: list = field(default_factory=list)
    skipped: list = field(default_factory=list)   # (source, label, reason)

    def __iter__(self):
        return iter(self.grains)

    def __len__(self):
        return len(self.grains)

    def __getitem__(self, i):
        return self.grains[i]

    def extend(self, other: "GrainSet"):
        self.grains.extend(other.grains)
        self.skipped.extend(other.skipped)

    @property
    def merged(self) -> list:
        """Grains that look like touching grains joined by a narrow neck (``Grain.lobes`` > 1)."""
        return [g for g in self.grains if g.lobes > 1]


def _to_gray(img: np.ndarray, path: str) -> np.ndarray:
    """Any image array -> 2-D array (colour converted to luminance, alpha dropped)."""
    if img.ndim == 3:
        if img.shape[2] == 4:
            img = img[:, :, :3]
        if img.shape[2] == 3:
            w = np.array([0.114, 0.587, 0.299])            # OpenCV order is BGR
            img = img.astype(np.float64) @ w
        elif img.shape[2] == 1:
            img = img[:, :, 0]
        else:
            raise ValueError(f"{path}: unsupported image with {img.shape[2]} channels")
    if img.ndim != 2:
        raise ValueError(f"{path}: expected a 2-D image, got shape {img.shape}")
    return img


def _binarize(gray: np.ndarray, path: str) -> np.ndarray:
    """Foreground mask of a single-grain image of either polarity. Two-valued images are split
    between their values; others are thresholded with Otsu's method. The foreground is the
    class that covers less of the image border (the grain must not touch it)."""
    import cv2

    if not np.isfinite(gray).all():
        raise ValueError(f"{path}: image contains NaN or infinite values")
    vals = np.unique(gray)
    if vals.size < 2:
        raise ValueError(f"{path}: image is uniform (every pixel = {vals[0]}); no grain to find")
    if vals.size == 2:
        fg = gray == vals[1]
    else:
        g = gray.astype(np.float64)
        g = (g - g.min()) / (g.max() - g.min()) * 255.0
        t, _ = cv2.threshold(np.round(g).astype(np.uint8), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        fg = g > t
    border = np.concatenate([fg[0], fg[-1], fg[:, 0], fg[:, -1]])
    if border.mean() > 0.5:
        fg = ~fg
    return fg


def _holes(crop: np.ndarray) -> np.ndarray:
    """Background pixels of a component crop that the outside cannot reach (4-connected)."""
    import cv2

    pad = np.pad(crop, 1).astype(np.uint8)
    mask = np.zeros((pad.shape[0] + 2, pad.shape[1] + 2), np.uint8)
    filled = pad.copy()
    cv2.floodFill(filled, mask, (0, 0), 1, flags=4)
    return (filled == 0)[1:-1, 1:-1]


def _check_min_area(min_area) -> None:
    if not (isinstance(min_area, (int, float, np.integer, np.floating)) and math.isfinite(min_area)
            and min_area >= 0):
        raise ValueError(f"min_area must be a number >= 0 (pixels), got {min_area!r}")


def _binary(fg, source: str = "") -> np.ndarray:
    """A 0/1 uint8 copy of a mask: booleans as they are, integers nonzero = grain; floats must be
    0 or 1 (a float mask of other values, e.g. a probability map, is refused: threshold it)."""
    a = np.asarray(fg)
    name = source or "mask"
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"{name}: mask must be a non-empty 2-D array, got shape {a.shape}")
    if a.dtype == bool:
        return np.ascontiguousarray(a, dtype=np.uint8)
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{name}: mask must hold numbers or booleans, got dtype {a.dtype}")
    if a.dtype.kind == "f":
        if not np.isfinite(a).all():
            raise ValueError(f"{name}: mask has NaN or infinite values")
        odd = (a != 0) & (a != 1)
        if odd.any():
            v = float(a[odd].flat[0])
            raise ValueError(f"{name}: mask is not binary (values such as {v:g} besides 0 and 1); "
                             "threshold it first, e.g. mask > 0.5")
    return np.ascontiguousarray(a != 0, dtype=np.uint8)


NECK = 0.5   # lobes: parts of a grain whose inscribed radius exceeds NECK x the grain's, joined by
#              necks narrower than that (two touching discs: neck ~0; a 3:1 ellipse: one lobe)


def _lobe_markers(crop: np.ndarray):
    """(number of lobes, marker image) of one component: the pieces of {distance to the
    background >= NECK x its maximum}; each must hold at least a few pixels."""
    import cv2

    dt = cv2.distanceTransform(np.pad(crop, 1), cv2.DIST_L2, 5)[1:-1, 1:-1]
    core = (dt >= NECK * dt.max()).astype(np.uint8)
    n, lab, st, _ = cv2.connectedComponentsWithStats(core, connectivity=8)
    keep = [k for k in range(1, n) if st[k, cv2.CC_STAT_AREA] >= 4]
    markers = np.zeros(crop.shape, np.int32)
    for i, k in enumerate(keep):
        markers[lab == k] = i + 1
    return len(keep), markers, dt


def _split_lobes(crop: np.ndarray, markers: np.ndarray, dt: np.ndarray) -> list:
    """Masks of the lobes: the markers grown inside the grain one pixel ring at a time, each
    pixel going to the front that reaches it first (a geodesic Voronoi split: the cut falls
    where the fronts meet, in the neck)."""
    import cv2

    lab = markers.copy()
    kernel = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    n = int(markers.max())
    for _ in range(crop.shape[0] + crop.shape[1]):
        free = (lab == 0) & (crop > 0)
        if not free.any():
            break
        grown = np.zeros_like(lab)
        for i in range(1, n + 1):
            d = cv2.dilate((lab == i).astype(np.uint8), kernel).astype(bool) & free & (grown == 0)
            grown[d] = i
        if not grown.any():
            break
        lab[grown > 0] = grown[grown > 0]
    return [(lab == i).astype(np.uint8) for i in range(1, n + 1)]


EDGE_MARGIN = 3   # px of clearance a grain needs from the image edge (or a mask's frame)
_FRAME_MAX = 4    # px: a grain-free band along the edge of a 0/1/2 mask wider than this is a margin, not a frame


def _check_edge_margin(m) -> int:
    if not (isinstance(m, (int, np.integer)) and m >= 1):
        raise ValueError(f"edge_margin must be an integer >= 1 (pixels of clearance from the image edge), got {m!r}")
    return int(m)


def frame_widths(grain: np.ndarray) -> tuple:
    """Widths (top, bottom, left, right) of the frame of a segmentation mask: the consecutive
    rows/columns along each edge holding no grain pixel (``grain`` true), if at most 4 px (a wider
    grain-free band is a margin of background, 0 here). Masks of
    segmenteverygrain draw such a 1-2 px frame of 0 or 2; a grain against it is cut by it."""
    g = np.asarray(grain, bool)

    def run(lines):
        k = 0
        for line in lines[:_FRAME_MAX + 1]:
            if line.any():
                break
            k += 1
        return k if k <= _FRAME_MAX else 0

    return run(g), run(g[::-1]), run(g.T), run(g.T[::-1])


def _edge_reason(bbox, shape, margin: int, frame=(0, 0, 0, 0)):
    """Why a grain with this bounding box (x0, y0, w, h) is too near the image edge, or None."""
    x0, y0, bw, bh = bbox
    h, w = shape
    gaps = (y0 - frame[0], h - (y0 + bh) - frame[1], x0 - frame[2], w - (x0 + bw) - frame[3])
    near = min(gaps)
    if near >= margin:
        return None
    if not any(frame) and near == 0:
        return "touches the image border (grain is cut)"
    where = "the mask's frame" if any(frame) else "the image edge"
    return (f"{near} px from {where} (edge_margin {margin} px): likely cut by it")


def grains_from_mask(fg: np.ndarray, source: str = "", min_area: float = 100,
                     connectivity: int = 8, tolerance: float = 0.0,
                     max_hole_px: float = 4, split_merged: bool = False,
                     edge_margin: int = EDGE_MARGIN, frame=(0, 0, 0, 0)) -> GrainSet:
    """Split a boolean foreground mask into grains (connected components).

    Components with less than ``edge_margin`` pixels of clearance from the image edge (or from
    the inner edge of ``frame``, the widths of a frame along the edges: see ``frame_widths``),
    with holes larger than ``max_hole_px`` pixels (smaller pin-holes are filled), or smaller
    than ``min_area`` pixels are skipped with a reason. ``tolerance`` > 0 simplifies outlines
    to within that many pixels.
    A component made of lobes joined by narrow necks (see ``NECK``), the look of touching grains
    thresholded together, gets ``Grain.lobes`` > 1 (listed by ``GrainSet.merged``); with
    ``split_merged`` it is cut into its lobes by a distance-transform watershed instead.
    """
    import cv2

    fg = _binary(fg, source)
    _check_min_area(min_area)
    edge_margin = _check_edge_margin(edge_margin)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=connectivity)
    out = GrainSet()
    for k in range(1, n):
        x0, y0, bw, bh, area = (int(v) for v in stats[k])
        why = _edge_reason((x0, y0, bw, bh), fg.shape, edge_margin, frame)
        if why:
            out.skipped.append((source, k, why))
            continue
        if area < min_area:
            out.skipped.append((source, k, f"too small: {area} px < min_area {min_area:g} px"))
            continue
        crop = np.ascontiguousarray(lab[y0:y0 + bh, x0:x0 + bw] == k, dtype=np.uint8)
        if _core.count_loops(crop) > 1:
            holes = _holes(crop)
            if holes.sum() > max_hole_px:
                out.skipped.append((source, k, f"has a hole of {int(holes.sum())} px "
                                    f"(> max_hole_px {max_hole_px:g})"))
                continue
            crop[holes] = 1  # pin-holes from thresholding or rotation are filled
        lobes, markers, dt = _lobe_markers(crop)
        if split_merged and lobes > 1:
            for i, piece in enumerate(_split_lobes(crop, markers, dt)):
                a = int(piece.sum())
                lab = k * 1000 + i + 1
                if a < min_area:
                    out.skipped.append((source, lab, f"lobe {i + 1} of grain {k} too small after the split: {a} px"))
                    continue
                ys, xs = np.nonzero(piece)
                piece = np.ascontiguousarray(piece[ys.min():ys.max() + 1, xs.min():xs.max() + 1])
                if _core.count_loops(piece) > 1:
                    out.skipped.append((source, lab, f"lobe {i + 1} of grain {k} is not one piece after the split"))
                    continue
                poly = _core.trace_outline(piece, tolerance) + np.array([x0 + xs.min(), y0 + ys.min()], float)
                out.grains.append(Grain(poly, source, lab, (x0 + int(xs.min()), y0 + int(ys.min()),
                                                            int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1), float(a)))
            continue
        poly = _core.trace_outline(crop, tolerance) + np.array([x0, y0], float)
        out.grains.append(Grain(poly, source, k, (x0, y0, bw, bh), float(area), lobes=lobes))
    return out


def mask_of_outline(outline, pad: int = 60) -> np.ndarray:
    """uint8 image (255 = grain) of the pixels whose centres lie inside a traced outline, on a
    canvas padded by ``pad`` pixels: for an outline traced from a mask, the grain's own pixels."""
    from matplotlib.path import Path as _Path

    o = np.asarray(outline, float)
    lo = np.floor(o.min(0)) - pad
    w, h = (np.ceil(o.max(0)) + pad - lo).astype(int) + 1
    ys, xs = np.mgrid[0:h, 0:w]
    inside = _Path(o).contains_points(np.c_[xs.ravel() + lo[0], ys.ravel() + lo[1]])
    return inside.reshape(h, w).astype(np.uint8) * 255


def rotated_masks(img, angles) -> list:
    """The grain image ``img`` (2-D, nonzero = grain) rotated about its foreground centroid by
    each of ``angles`` (degrees, counter-clockwise on screen; bilinear, thresholded at half), as
    boolean masks on a canvas padded so that no angle pushes the grain over the border."""
    import cv2

    u8 = (np.asarray(img) > 0).astype(np.uint8) * 255
    pad = int(np.ceil(np.hypot(*u8.shape) - min(u8.shape))) // 2 + 2   # room for any angle
    u8 = cv2.copyMakeBorder(u8, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
    h, w = u8.shape
    ys, xs = np.nonzero(u8)
    centre = (float(xs.mean()), float(ys.mean()))
    return [cv2.warpAffine(u8, cv2.getRotationMatrix2D(centre, float(a), 1.0), (w, h), flags=cv2.INTER_LINEAR) > 127
            for a in angles]


def grain_of_image(img) -> Grain:
    """The one grain of a single-grain image array: a boolean mask, or a two-valued or grey image
    of either polarity (the grain is the class that covers less of the border; Otsu for grey). It must not touch the array's
    border (pad a tight crop: ``np.pad(mask, 2)``); no grain or several is an error."""
    a = np.asarray(img)
    fg = a if a.dtype == bool else _binarize(a, "image")   # the class that covers less of the border
    gs = grains_from_mask(fg, "image", min_area=0, edge_margin=1)
    if len(gs) != 1:
        why = "; ".join(r for _, _, r in gs.skipped[:3])
        raise ValueError(f"image: expected one grain, found {len(gs)}" + (f" ({why})" if why else ""))
    return gs[0]


def _looks_like_labels(gray: np.ndarray) -> bool:
    """An integer image wider than 8 bits, with more than 3 values and piecewise constant (most
    pixels equal their right neighbour): a label image (each value one grain), not a photo."""
    if gray.dtype.kind not in "iu" or gray.dtype.itemsize < 2:
        return False
    if np.unique(gray[:: max(1, gray.shape[0] // 256), :: max(1, gray.shape[1] // 256)]).size <= 3:
        return False
    return float(np.mean(gray[:, 1:] == gray[:, :-1])) > 0.9


def grains_from_labels(labels: np.ndarray, source: str = "", min_area: float = 100, tolerance: float = 0.0,
                       edge_margin: int = EDGE_MARGIN) -> GrainSet:
    """Grains of a label image (each nonzero value one grain), each cut from its own bounding
    box: the cost is that of the grains' pixels, not labels x image. A label in several pieces
    keeps its largest (the others are listed as skipped)."""
    lab = np.asarray(labels)
    if lab.ndim != 2 or lab.size == 0:
        raise ValueError(f"{source or 'labels'}: label image must be a non-empty 2-D array, got shape {lab.shape}")
    if lab.dtype.kind not in "iu":
        raise ValueError(f"{source or 'labels'}: a label image holds integers, got dtype {lab.dtype}")
    _check_min_area(min_area)
    edge_margin = _check_edge_margin(edge_margin)
    h, w = lab.shape
    out = GrainSet()
    # bounding boxes from the runs of equal labels along each row (far fewer than pixels):
    # a run starts where the label changes, ends before the next start
    change = np.ones((h, w), bool)
    change[:, 1:] = lab[:, 1:] != lab[:, :-1]
    ry, rx = np.nonzero(change)                      # run starts, row by row
    v = lab[ry, rx]
    nxt = np.r_[rx[1:], 0]
    end = np.where(np.r_[ry[1:] == ry[:-1], False], nxt, w) - 1    # last pixel of each run
    keep = v != 0
    if not keep.any():
        return out
    v, ry, rx, end = v[keep], ry[keep], rx[keep], end[keep]
    order = np.argsort(v, kind="stable")
    v, ry, rx, end = v[order], ry[order], rx[order], end[order]
    starts = np.flatnonzero(np.r_[True, v[1:] != v[:-1]])
    y0s, y1s = np.minimum.reduceat(ry, starts), np.maximum.reduceat(ry, starts)
    x0s, x1s = np.minimum.reduceat(rx, starts), np.maximum.reduceat(end, starts)
    for i, st in enumerate(starts):
        val = int(v[st])
        x0, y0, x1, y1 = int(x0s[i]), int(y0s[i]), int(x1s[i]), int(y1s[i])
        why = _edge_reason((x0, y0, x1 - x0 + 1, y1 - y0 + 1), (h, w), edge_margin)
        if why:
            out.skipped.append((source, val, why))
            continue
        # the crop with one pixel of room on every side (the edge check leaves at least that)
        crop = lab[y0 - 1:y1 + 2, x0 - 1:x1 + 2] == val
        part = grains_from_mask(crop, source, min_area, tolerance=tolerance, edge_margin=1)
        for g in part.grains:
            g.label = val
            g.outline = g.outline + np.array([x0 - 1, y0 - 1], float)
            bx, by, bw, bh = g.bbox
            g.bbox = (bx + x0 - 1, by + y0 - 1, bw, bh)
        part.grains.sort(key=lambda g: -g.area_px)
        out.grains.extend(part.grains[:1])
        out.skipped.extend((s, val, r) for s, _, r in part.skipped)
        if len(part.grains) > 1:
            out.skipped.append((source, val, f"label split into {len(part.grains)} pieces; largest kept"))
    return out


def _read_image(path: str, kind: str, min_area: float, tolerance: float, split: bool = False,
                edge_margin: int = EDGE_MARGIN) -> GrainSet:
    import cv2

    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{path}: not a readable image")
    if img.size == 0:
        raise ValueError(f"{path}: image is empty")
    return _grains_of_image(img, path, kind, min_area, tolerance, split, edge_margin)


def _grains_of_image(img: np.ndarray, path: str, kind: str, min_area: float, tolerance: float,
                     split: bool = False, edge_margin: int = EDGE_MARGIN) -> GrainSet:
    if kind == "labels" and img.ndim == 3 and img.shape[2] >= 3 and not (
            np.array_equal(img[:, :, 0], img[:, :, 1]) and np.array_equal(img[:, :, 0], img[:, :, 2])):
        raise ValueError(f"{path}: a colour image, not a label image (a label image has one integer "
                         "channel; with a folder of photos and masks, choose the masks with --glob)")
    if img.dtype == bool:
        img = img.astype(np.uint8)
    gray = _to_gray(img, path)
    if kind == "auto":
        if gray.dtype == np.uint8:
            vals = np.unique(gray)
            kind = "mask012" if set(vals.tolist()) <= {0, 1, 2} and 2 in vals and 1 in vals else "image"
        else:
            kind = "labels" if _looks_like_labels(gray) else "image"
    if kind == "mask012":
        # segmentation masks: 0 background, 1 grain, 2 boundary line between touching grains,
        # often inside a frame of 0/2 along the edge: the clearance counts from the frame
        fg = gray == 1
        return grains_from_mask(fg, path, min_area, connectivity=4, tolerance=tolerance, split_merged=split,
                                edge_margin=edge_margin, frame=frame_widths(fg))
    if kind == "labels":
        if gray.dtype.kind not in "iu":
            raise ValueError(f"{path}: a label image holds integers, got {gray.dtype} pixels")
        return grains_from_labels(gray, path, min_area, tolerance, edge_margin)
    if kind in ("image", "binary"):
        fg = _binarize(gray, path)
        if fg.all() or not fg.any():
            raise ValueError(f"{path}: no foreground/background split (all pixels one class)")
        return grains_from_mask(fg, path, min_area, tolerance=tolerance, split_merged=split, edge_margin=edge_margin)
    raise ValueError(f"unknown kind {kind!r}: use auto, image, binary, mask012 or labels")


def _read_geojson(path: str, min_area: float) -> GrainSet:
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    if isinstance(doc, dict) and doc.get("type") == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise ValueError(f"{path}: FeatureCollection without a list of features")
    elif isinstance(doc, dict):
        feats = [doc]
    else:
        raise ValueError(f"{path}: GeoJSON must be an object (a FeatureCollection, Feature or Polygon), "
                         f"got {type(doc).__name__}")
    out = GrainSet()
    for i, ft in enumerate(feats):
        geom = ft.get("geometry", ft) if isinstance(ft, dict) else None
        kind = geom.get("type") if isinstance(geom, dict) else type(geom).__name__
        if not isinstance(geom, dict) or kind != "Polygon":
            out.skipped.append((path, i, f"geometry is {kind}, not Polygon"))
            continue
        rings = geom.get("coordinates")
        if not isinstance(rings, list) or not rings:
            out.skipped.append((path, i, "Polygon has no coordinate rings"))
            continue
        if len(rings) > 1:
            out.skipped.append((path, i, _inner_ring_reason(rings)))
            continue
        try:
            ring = np.asarray(rings[0], float)
        except (ValueError, TypeError):
            out.skipped.append((path, i, "ring positions are not all numbers of equal dimension"))
            continue
        if ring.ndim != 2 or ring.shape[1] < 2:
            out.skipped.append((path, i, f"ring positions must be [x, y] (or [x, y, z]) pairs, got shape {ring.shape}"))
            continue
        ring = ring[:, :2]                      # GeoJSON positions may carry an altitude
        if not np.isfinite(ring).all():
            out.skipped.append((path, i, "ring has non-finite coordinates"))
            continue
        if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
            ring = ring[:-1]
        if ring.shape[0] < 3:
            out.skipped.append((path, i, "ring has fewer than 3 points"))
            continue
        x, y = ring[:, 0], ring[:, 1]
        area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        if area < min_area:
            out.skipped.append((path, i, f"too small: {area:.0f} px < min_area {min_area:g} px"))
            continue
        x0, y0 = x.min(), y.min()
        out.grains.append(Grain(np.ascontiguousarray(ring), path, i, (x0, y0, x.max() - x0, y.max() - y0), float(area)))
    return out


def _inner_ring_reason(rings) -> str:
    """Why a polygon with several rings is skipped: a hole when the second ring lies inside the
    first, else rings side by side (a MultiPolygon written as one Polygon)."""
    try:
        from matplotlib.path import Path as _Path

        outer = np.asarray(rings[0], float)[:, :2]
        inner = np.asarray(rings[1], float)[:, :2]
        if _Path(outer).contains_points(inner).all():
            return "has a hole (polygon with an inner ring)"
        return "its rings are not nested (separate outlines in one Polygon: write them as features)"
    except (ValueError, TypeError, IndexError):
        return "has several rings that cannot be read"


def read_grains(paths, kind: str = "auto", min_area: float = 100,
                tolerance: float = 0.0, strict: bool = False, split_merged: bool = False,
                edge_margin: int = EDGE_MARGIN, pattern: str | None = None) -> GrainSet:
    """Read grains from files or folders.

    ``paths``: a path or an iterable of paths (images, ``.geojson``/``.json``, folders of
    these, read in sorted order), or an image array (2-D, or 3-D colour) read the same way. ``kind`` for images: ``auto`` (0/1/2 segmentation masks are
    recognised, anything else is a single- or multi-grain image of either polarity, binary or
    thresholded with Otsu), ``image``, ``mask012`` or ``labels`` (each nonzero value is one
    grain). Grains under ``min_area`` pixels, touching the border or with holes are skipped
    with a reason (see ``GrainSet.skipped``). A file that cannot be read (not an image, blank,
    malformed GeoJSON) is skipped the same way, as label -1 with its reason, when it is one of
    several; with ``strict`` (or when it is the only input) its error stops the read.
    Likely merged grains (touching grains joined by a narrow neck) are flagged
    (``GrainSet.merged``) or, with ``split_merged``, cut apart (binary and 0/1/2 images).
    ``edge_margin``: pixels of clearance a grain needs from the image edge, or from the frame
    of a 0/1/2 mask (default 3); nearer ones are likely cut and are skipped with that reason.
    ``pattern``: in folders, read only the files whose names match it (``"*_mask.tif"``).
    Integer images wider than 8 bits that are piecewise constant are read as label images.
    """
    _check_min_area(min_area)
    _check_edge_margin(edge_margin)
    if isinstance(paths, np.ndarray):
        if paths.ndim not in (2, 3) or paths.size == 0:
            raise ValueError(f"image array must be 2-D (or 3-D colour), got shape {paths.shape}")
        return _grains_of_image(paths, "array", kind, min_area, tolerance, split_merged, edge_margin)
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = list(paths)
    out = GrainSet()
    lenient = not strict and (len(paths) > 1 or any(Path(p).is_dir() for p in paths))
    for p in paths:
        p = Path(p)
        if p.is_dir():
            files = sorted(q for q in p.iterdir()
                           if q.suffix.lower() in IMAGE_SUFFIXES | {".geojson", ".json"}
                           and (pattern is None or fnmatch.fnmatch(q.name, pattern)))
            if not files:
                what = f" matching {pattern!r}" if pattern else ""
                raise ValueError(f"{p}: folder has no image or GeoJSON files{what}")
            out.extend(read_grains(files, kind, min_area, tolerance, strict=strict, split_merged=split_merged,
                                   edge_margin=edge_margin))
        elif not p.exists():
            raise FileNotFoundError(f"{p}: no such file or folder")
        else:
            try:
                if p.suffix.lower() in (".geojson", ".json"):
                    out.extend(_read_geojson(str(p), min_area))
                else:
                    out.extend(_read_image(str(p), kind, min_area, tolerance, split_merged, edge_margin))
            except ValueError as e:
                if not lenient:
                    raise
                out.skipped.append((str(p), -1, f"file skipped: {e}"))
    return out
