"""Label images (one integer per grain, 0 background) to grains."""
from __future__ import annotations

import numpy as np

from .grains import GrainSet
from .masks import EDGE_MARGIN, check_edge_margin, check_min_area, edge_reason, grains_from_mask


def looks_like_labels(gray: np.ndarray) -> bool:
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
    keeps its largest (a note in ``GrainSet.notes`` says so: the grain is read all the same)."""
    lab = np.asarray(labels)
    if lab.ndim != 2 or lab.size == 0:
        raise ValueError(f"{source or 'labels'}: label image must be a non-empty 2-D array, got shape {lab.shape}")
    if lab.dtype.kind not in "iu":
        raise ValueError(f"{source or 'labels'}: a label image holds integers, got dtype {lab.dtype}")
    check_min_area(min_area)
    edge_margin = check_edge_margin(edge_margin)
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
        why = edge_reason((x0, y0, x1 - x0 + 1, y1 - y0 + 1), (h, w), edge_margin)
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
            out.notes.append((source, val, f"label split into {len(part.grains)} pieces; largest kept"))
    return out
