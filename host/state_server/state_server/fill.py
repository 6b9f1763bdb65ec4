"""Object fill (thesis Table 2 and Appendix B): treat the map as an image and fill small closed
blobs that contain a proximity hit, so object interiors stop attracting the robots.

Appendix B: BW = p > 0.49; bwareaopen(BW, 125); imclearborder(BW, 8); bwlabel(BW, 8); every
blob under 800 cells with a cell > 0.7 is set to 1. Removing whole components does not change
the others, so one 8-connected labelling (OpenCV connectedComponentsWithStats) does all four.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .config import FillConfig


@dataclass
class FillResult:
    blobs: int          # candidate blobs after the area and border rules
    filled: int         # blobs that were filled
    cells: int          # cells set to the fill value

    def as_dict(self) -> dict[str, int]:
        return {"blobs": self.blobs, "filled": self.filled, "cells": self.cells}


def _solidity(mask: np.ndarray) -> float:
    """Blob area over its convex-hull area (1 for a convex blob)."""
    pts = cv2.findNonZero(mask)
    hull = cv2.convexHull(pts)
    # Hull of cell centres misses half a cell all round: measure it on the pixel-corner scale.
    hull_area = cv2.contourArea(hull) + 0.5 * cv2.arcLength(hull, True) + 1.0
    return float(np.count_nonzero(mask)) / max(hull_area, 1.0)


def fill_mask(p: np.ndarray, cfg: FillConfig) -> tuple[np.ndarray, FillResult]:
    """Cells to fill (bool mask, same shape as p) and a summary. Does not modify p."""
    rows, cols = p.shape
    bw = (p > cfg.threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(bw, connectivity=8, ltype=cv2.CV_32S)
    left = stats[:, cv2.CC_STAT_LEFT]
    top = stats[:, cv2.CC_STAT_TOP]
    width = stats[:, cv2.CC_STAT_WIDTH]
    height = stats[:, cv2.CC_STAT_HEIGHT]
    area = stats[:, cv2.CC_STAT_AREA]
    # Label 0 is the background (p <= threshold).
    touches = (left == 0) | (top == 0) | (left + width >= cols) | (top + height >= rows)
    candidate = (area >= cfg.min_area) & ~touches
    candidate[0] = False
    small = candidate & (area < cfg.max_area)
    hits = p > cfg.hit_threshold
    hit_labels = np.zeros(n, dtype=bool)
    hit_labels[np.unique(labels[hits])] = True
    chosen = small & hit_labels
    if cfg.min_solidity > 0:
        for lab in np.flatnonzero(chosen):
            x0, y0, w, h = left[lab], top[lab], width[lab], height[lab]
            sub = (labels[y0:y0 + h, x0:x0 + w] == lab).astype(np.uint8)
            if _solidity(sub) < cfg.min_solidity:
                chosen[lab] = False
    mask = chosen[labels]
    return mask, FillResult(int(candidate.sum()), int(chosen.sum()), int(mask.sum()))


def object_fill(p: np.ndarray, cfg: FillConfig, value: float | None = None) -> FillResult:
    """Apply the fill in place: chosen blobs get `value` (default cfg.fill_value)."""
    mask, result = fill_mask(p, cfg)
    if result.cells:
        p[mask] = cfg.fill_value if value is None else value
    return result
