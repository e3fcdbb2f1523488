"""Grain sources: binary/grey/colour images, label masks, GeoJSON polygons and folders.

Every grain becomes a :class:`Grain`: an outline polygon in pixel coordinates (x = column,
y = row, so y points down as in the image) with its provenance. Grains that cannot be measured
honestly (touching the image border, with holes, too small) are not returned; each one is
listed in ``GrainSet.skipped`` with the reason.
"""
from .grains import IMAGE_SUFFIXES, Grain, GrainSet
from .labels import grains_from_labels
from .masks import EDGE_MARGIN, frame_widths, grain_of_image, grains_from_mask, mask_of_outline, rotated_masks
from .read import read_grains

__all__ = ["Grain", "GrainSet", "read_grains", "grains_from_mask", "grains_from_labels", "mask_of_outline", "rotated_masks",
           "IMAGE_SUFFIXES", "EDGE_MARGIN", "frame_widths", "grain_of_image"]
