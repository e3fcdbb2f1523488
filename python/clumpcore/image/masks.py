"""Binary masks to grains: grey levels to a two-level mask, holes, touching grains split at narrow
necks, clearance from the image edge or a 0/1/2 mask's frame, one outline per connected component."""
from __future__ import annotations

import math

import cv2
import numpy as np
from matplotlib.path import Path as _Path

from .. import _core
from .grains import Grain, GrainSet


def to_gray(img: np.ndarray, path: str) -> np.ndarray:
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


def binarize(gray: np.ndarray, path: str) -> np.ndarray:
    """Foreground mask of a single-grain image of either polarity. Two-valued images are split
    between their values; others are thresholded with Otsu's method. The foreground is the
    class that covers less of the image border (the grain must not touch it)."""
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


def hole_pixels(crop: np.ndarray) -> np.ndarray:
    """Background pixels of a component crop that the outside cannot reach (4-connected)."""
    pad = np.pad(crop, 1).astype(np.uint8)
    mask = np.zeros((pad.shape[0] + 2, pad.shape[1] + 2), np.uint8)
    filled = pad.copy()
    cv2.floodFill(filled, mask, (0, 0), 1, flags=4)
    return (filled == 0)[1:-1, 1:-1]


def check_min_area(min_area) -> None:
    if not (isinstance(min_area, (int, float, np.integer, np.floating)) and math.isfinite(min_area)
            and min_area >= 0):
        raise ValueError(f"min_area must be a number >= 0 (pixels), got {min_area!r}")


def binary(fg, source: str = "") -> np.ndarray:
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


def lobe_markers(crop: np.ndarray):
    """(number of lobes, marker image) of one component: the pieces of {distance to the
    background >= NECK x its maximum}; each must hold at least a few pixels."""
    dt = cv2.distanceTransform(np.pad(crop, 1), cv2.DIST_L2, 5)[1:-1, 1:-1]
    core = (dt >= NECK * dt.max()).astype(np.uint8)
    n, lab, st, _ = cv2.connectedComponentsWithStats(core, connectivity=8)
    keep = [k for k in range(1, n) if st[k, cv2.CC_STAT_AREA] >= 4]
    markers = np.zeros(crop.shape, np.int32)
    for i, k in enumerate(keep):
        markers[lab == k] = i + 1
    return len(keep), markers, dt


def split_lobes(crop: np.ndarray, markers: np.ndarray, dt: np.ndarray) -> list:
    """Masks of the lobes: the markers grown inside the grain one pixel ring at a time, each
    pixel going to the front that reaches it first (a geodesic Voronoi split: the cut falls
    where the fronts meet, in the neck)."""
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
FRAME_MAX = 4    # px: a grain-free band along the edge of a 0/1/2 mask wider than this is a margin, not a frame


def check_edge_margin(m) -> int:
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
        for line in lines[:FRAME_MAX + 1]:
            if line.any():
                break
            k += 1
        return k if k <= FRAME_MAX else 0

    return run(g), run(g[::-1]), run(g.T), run(g.T[::-1])


def edge_reason(bbox, shape, margin: int, frame=(0, 0, 0, 0)):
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


def band_half_width(d_grain: np.ndarray, grain: np.ndarray, band: np.ndarray) -> float:
    """Half the width of a 0/1/2 mask's boundary band (px), from the band pixels next to a grain
    (``d_grain``: each pixel's distance to the nearest grain pixel) that face the background: the
    distance from there to the background is the band's width plus one pixel where it separates a
    grain from the background (segmentation masks draw it 4-6 px wide); the median over the
    image, halved."""
    background = ~grain & ~band
    d_bg = cv2.distanceTransform((~background).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    w = d_bg[band & (d_grain <= 1.0)]
    w = w[w < 15]           # a band between two grains runs far from any background
    return float(np.median(w)) / 2 if len(w) else 0.0


def share_band(lab: np.ndarray, band: np.ndarray, frame=(0, 0, 0, 0)) -> np.ndarray:
    """The label image ``lab`` (0 background) grown into the boundary ``band`` (true pixels; a
    0/1/2 mask's 2s) by half the band's width (``band_half_width``): each band pixel within that
    distance of a grain goes to its nearest grain, so every grain's outline runs along the band's
    mid-line, where the segmentation drew it, at a constant distance from its own pixels (a
    Voronoi split of the band would leave spikes at the points where three regions meet). Band
    pixels in the ``frame`` stay background."""
    band = np.asarray(band, bool).copy()
    h, w = band.shape
    t, b, l, r = frame
    outside = np.zeros_like(band)
    outside[:t], outside[h - b:], outside[:, :l], outside[:, w - r:] = True, True, True, True
    band &= ~outside
    if not band.any() or not (lab > 0).any():
        return lab
    # the nearest grain pixel of every pixel: OpenCV numbers the zero pixels of its input in
    # raster order (DIST_LABEL_PIXEL), so the owner of zero pixel i is lab.flat[grains[i - 1]]
    src = (lab == 0).astype(np.uint8)
    _, nearest = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    d_grain = cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    reach = band_half_width(d_grain, lab > 0, band)
    grains = np.flatnonzero(lab.ravel() > 0)
    owner = lab.ravel()[grains]
    take = band & (d_grain <= reach)
    out = lab.copy()
    out[take] = owner[nearest[take] - 1]
    return out


def grains_from_mask(fg: np.ndarray, source: str = "", min_area: float = 100,
                     connectivity: int = 8, tolerance: float = 0.0,
                     max_hole_px: float = 4, split_merged: bool = False,
                     edge_margin: int = EDGE_MARGIN, frame=(0, 0, 0, 0), band=None) -> GrainSet:
    """Split a boolean foreground mask into grains (connected components).

    Components with less than ``edge_margin`` pixels of clearance from the image edge (or from
    the inner edge of ``frame``, the widths of a frame along the edges: see ``frame_widths``),
    with holes larger than ``max_hole_px`` pixels (smaller pin-holes are filled), or smaller
    than ``min_area`` pixels are skipped with a reason. ``tolerance`` > 0 simplifies outlines
    to within that many pixels.
    A component made of lobes joined by narrow necks (see ``NECK``), the look of touching grains
    thresholded together, gets ``Grain.lobes`` > 1 (listed by ``GrainSet.merged``); with
    ``split_merged`` it is cut into its lobes by a distance-transform watershed instead (the
    pieces get labels after the mask's last component, ``Grain.parent`` the one they came from).
    ``band`` (a 0/1/2 mask's boundary pixels): each grain also gets its half of the band (see
    ``share_band``); the edge and size checks stay on the grain pixels themselves.
    """
    fg = binary(fg, source)
    check_min_area(min_area)
    edge_margin = check_edge_margin(edge_margin)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=connectivity)
    if band is not None:
        lab = share_band(lab, band, frame)
    H, W = fg.shape
    out = GrainSet()
    next_label = n
    for k in range(1, n):
        x0, y0, bw, bh, area = (int(v) for v in stats[k])
        why = edge_reason((x0, y0, bw, bh), fg.shape, edge_margin, frame)
        if why:
            out.skipped.append((source, k, why))
            continue
        if area < min_area:
            out.skipped.append((source, k, f"too small: {area} px < min_area {min_area:g} px"))
            continue
        if band is not None:
            # the grain with its half of the band: a box grown by the band's reach (its pixels
            # lie nearer this grain than anything else, so within the band's width of it)
            g = 8
            x0, y0 = max(0, x0 - g), max(0, y0 - g)
            bw, bh = min(W, x0 + bw + 2 * g) - x0, min(H, y0 + bh + 2 * g) - y0
            crop = np.ascontiguousarray(lab[y0:y0 + bh, x0:x0 + bw] == k, dtype=np.uint8)
            area = int(crop.sum())
            ys, xs = np.nonzero(crop)
            x0, y0 = x0 + int(xs.min()), y0 + int(ys.min())
            crop = np.ascontiguousarray(crop[ys.min():ys.max() + 1, xs.min():xs.max() + 1])
            bh, bw = crop.shape
        else:
            crop = np.ascontiguousarray(lab[y0:y0 + bh, x0:x0 + bw] == k, dtype=np.uint8)
        if _core.count_loops(crop) > 1:
            holes = hole_pixels(crop)
            if holes.sum() > max_hole_px:
                out.skipped.append((source, k, f"has a hole of {int(holes.sum())} px "
                                    f"(> max_hole_px {max_hole_px:g})"))
                continue
            crop[holes] = 1  # pin-holes from thresholding or rotation are filled
        lobes, markers, dt = lobe_markers(crop)
        if split_merged and lobes > 1:
            for i, piece in enumerate(split_lobes(crop, markers, dt)):
                a = int(piece.sum())
                label, next_label = next_label, next_label + 1
                if a < min_area:
                    out.skipped.append((source, label, f"lobe {i + 1} of grain {k} too small after the split: {a} px"))
                    continue
                ys, xs = np.nonzero(piece)
                piece = np.ascontiguousarray(piece[ys.min():ys.max() + 1, xs.min():xs.max() + 1])
                if _core.count_loops(piece) > 1:
                    out.skipped.append((source, label, f"lobe {i + 1} of grain {k} is not one piece after the split"))
                    continue
                poly = _core.trace_outline(piece, tolerance) + np.array([x0 + xs.min(), y0 + ys.min()], float)
                out.grains.append(Grain(poly, source, label, (x0 + int(xs.min()), y0 + int(ys.min()),
                                                              int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1), float(a),
                                        parent=k))
            continue
        poly = _core.trace_outline(crop, tolerance) + np.array([x0, y0], float)
        out.grains.append(Grain(poly, source, k, (x0, y0, bw, bh), float(area), lobes=lobes))
    return out


def mask_of_outline(outline, pad: int = 60) -> np.ndarray:
    """uint8 image (255 = grain) of the pixels whose centres lie inside a traced outline, on a
    canvas padded by ``pad`` pixels: for an outline traced from a mask, the grain's own pixels."""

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
    fg = a if a.dtype == bool else binarize(a, "image")   # the class that covers less of the border
    gs = grains_from_mask(fg, "image", min_area=0, edge_margin=1)
    if len(gs) != 1:
        why = "; ".join(r for _, _, r in gs.skipped[:3])
        raise ValueError(f"image: expected one grain, found {len(gs)}" + (f" ({why})" if why else ""))
    return gs[0]
