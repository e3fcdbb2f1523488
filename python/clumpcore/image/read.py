"""Reading grain sources: image files (binary, grey, colour, 0/1/2 masks, label images), GeoJSON
polygons and folders of them."""
from __future__ import annotations

import fnmatch
import json
import os
from pathlib import Path

import cv2
import numpy as np
from matplotlib.path import Path as _Path

from .grains import IMAGE_SUFFIXES, Grain, GrainSet
from .labels import grains_from_labels, looks_like_labels
from .masks import EDGE_MARGIN, binarize, check_edge_margin, check_min_area, frame_widths, grains_from_mask, to_gray

# a damaged image is refused in one line of ours: OpenCV's own [ERROR] lines before it say nothing more
cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)


def _read_image(path: str, kind: str, min_area: float, tolerance: float, split: bool = False,
                edge_margin: int = EDGE_MARGIN) -> GrainSet:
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
    if kind == "auto" and img.ndim == 3 and img.shape[2] >= 3 and not (
            np.array_equal(img[:, :, 0], img[:, :, 1]) and np.array_equal(img[:, :, 0], img[:, :, 2])):
        # a colour image is a mask only when it holds two colours (a grain colour on a background)
        colours = np.unique(img[:, :, :3].reshape(-1, 3), axis=0)
        if len(colours) != 2:
            raise ValueError(f"{path}: a colour image with {len(colours)} colours (a photo or an overlay), not a "
                             "mask: give a two-level mask, a 0/1/2 mask or a label image (with a folder of photos "
                             "and masks, choose the masks with --glob)")
    gray = to_gray(img, path)
    if kind == "auto":
        if gray.dtype == np.uint8:
            vals = np.unique(gray)
            kind = "mask012" if set(vals.tolist()) <= {0, 1, 2} and 2 in vals and 1 in vals else "image"
        else:
            kind = "labels" if looks_like_labels(gray) else "image"
    if kind == "mask012":
        # segmentation masks: 0 background, 1 grain, 2 boundary line between touching grains,
        # often inside a frame of 0/2 along the edge: the clearance counts from the frame
        # each grain's outline is the mid-line of the band around it: the 2s are shared out
        fg = gray == 1
        return grains_from_mask(fg, path, min_area, connectivity=4, tolerance=tolerance, split_merged=split,
                                edge_margin=edge_margin, frame=frame_widths(fg), band=gray == 2)
    if kind == "labels":
        if gray.dtype.kind not in "iu":
            raise ValueError(f"{path}: a label image holds integers, got {gray.dtype} pixels")
        return grains_from_labels(gray, path, min_area, tolerance, edge_margin)
    if kind in ("image", "binary"):
        fg = binarize(gray, path)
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
    except RecursionError:
        raise ValueError(f"{path}: JSON nested too deeply to be GeoJSON") from None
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
        x0, y0 = x.min(), y.min()
        ext = max(x.max() - x0, y.max() - y0)
        if not ext <= 1e12:
            out.skipped.append((path, i, f"ring spans {ext:.3g} units: too large for the geometry's double "
                                         "precision (pixel or metre coordinates span far less)"))
            continue
        # the area about the ring's own corner: at a large offset (map coordinates) the shoelace
        # sum of absolute coordinates cancels to nothing
        xs, ys = x - x0, y - y0
        area = 0.5 * abs(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1)))
        off = max(abs(x0), abs(y0))
        if off > 1e11 * max(ext, 1e-300):
            out.skipped.append((path, i, f"ring of size {ext:.3g} at an offset of {off:.3g}: below the "
                                         "coordinates' double-precision resolution"))
            continue
        if off > 1e3 * ext:
            # far from the origin (map coordinates): measured about its own corner, which a shape
            # does not depend on; the bounding box keeps where it is
            ring = np.column_stack([xs, ys])
        if area < min_area:
            out.skipped.append((path, i, f"too small: {area:.0f} px < min_area {min_area:g} px"))
            continue
        out.grains.append(Grain(np.ascontiguousarray(ring), path, i, (x0, y0, x.max() - x0, y.max() - y0), float(area)))
    return out


def _inner_ring_reason(rings) -> str:
    """Why a polygon with several rings is skipped: a hole when the second ring lies inside the
    first, else rings side by side (a MultiPolygon written as one Polygon)."""
    try:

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
    check_min_area(min_area)
    check_edge_margin(edge_margin)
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
