"""Footprints of surfaces: coordinates in a horizontal plane, robust extents, connected
components of occupied cells and the depth of the flat surface a level belongs to."""

from __future__ import annotations

import numpy as np

from simstairs.validation import unit_vector

from .quantile import percentile_columns
from .vec import cross3

__all__ = ["cell_labels", "components", "flat_surface_depth", "horizontal", "horizontal_basis",
           "minor_extent", "minor_extent_2d", "surface_depth"]


def horizontal_basis(up: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal rows spanning the plane orthogonal to unit `up` (deterministic)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = ref - (ref @ up) * up
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return np.stack([e1, e2])


def horizontal(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, 2) coordinates of points (N, 3) in a plane perpendicular to unit `u`."""
    e1 = cross3(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    return points @ np.stack([e1, cross3(u, e1)], axis=1)


def minor_extent_2d(xy: np.ndarray) -> float:
    """Robust (5-95 %) extent, m, of plane coordinates (M, 2) along their minor axis: the
    least 5-95 % extent over directions 5 deg apart. Percentiles along each direction
    ignore a few stray points, where the scatter matrix's axes do not (a few points metres
    away turn them)."""
    ang = np.radians(np.arange(0.0, 180.0, 5.0))
    # every k-th point beyond 512 (deterministic; percentiles of 512 points are within ~1 %)
    xy = xy[::max(1, xy.shape[0] // 512)]
    proj = xy @ np.stack([np.cos(ang), np.sin(ang)])
    lo, hi = percentile_columns(proj, [5.0, 95.0])
    return float(np.min(hi - lo))


def minor_extent(p: np.ndarray, u: np.ndarray) -> float:
    """Robust (5-95 %) extent, m, of points (M, 3) along the minor axis of their footprint
    in the plane perpendicular to unit `u`: a tread's depth however the stair is yawed."""
    return minor_extent_2d(horizontal(p, u))


def cell_labels(xy: np.ndarray, cell_m: float) -> tuple[np.ndarray, int]:
    """((M,) int component 1..n of each point, n): the 8-connected components of the cells
    (`cell_m` grid, m) that points xy (M, 2) m occupy in a plane."""
    from scipy import ndimage

    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    occupied = np.zeros(tuple(ij.max(axis=0) + 1), dtype=bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    comp, n = ndimage.label(occupied, structure=np.ones((3, 3), dtype=bool))
    return comp[ij[:, 0], ij[:, 1]], int(n)


def components(xy: np.ndarray, cell_m: float) -> list[np.ndarray]:
    """Index arrays into xy (M, 2) m of the points of each `cell_labels` component."""
    of, n = cell_labels(xy, cell_m)
    return [np.flatnonzero(of == j) for j in range(1, n + 1)]


def surface_depth(points: np.ndarray, level: np.ndarray, up: np.ndarray, **params) -> float:
    """Depth, m (`minor_extent_2d`), of the flat surface a set of points at one height (a
    height level) belongs to, whatever a segmenter called the rest. A segmenter often calls
    only the near strip of the floor beyond the top step (or below the last step of a
    descent) tread: that strip is as shallow as a tread, the surface it belongs to is not.

    points: (N, 3) m; level: index array of the level's points; up: (3,) unit. The surface:
    the points within `band_m` (0.03) of the level's median height, on a horizontal grid of
    `cell_m` (0.08) cells, without the cells that also hold points up to `wall_m` (0.3)
    above or below the band (walls, risers, stair sides: a wall beside a tread would
    otherwise join it with a long strip), 8-connected to a cell of the level's own points.
    params: band_m, cell_m, wall_m (metres)."""
    u = unit_vector(up)
    return flat_surface_depth(points @ u, horizontal(points, u), np.asarray(level), **params)


def flat_surface_depth(h: np.ndarray, xy: np.ndarray, level: np.ndarray, band_m: float = 0.03,
                   cell_m: float = 0.08, wall_m: float = 0.3) -> float:
    """`surface_depth` on precomputed heights h (N,) and horizontal coordinates xy (N, 2)."""
    from scipy import ndimage

    hl = h - float(np.median(h[level]))
    is_level = np.zeros(h.shape[0], dtype=bool)
    is_level[level] = True
    near = np.abs(hl) < wall_m
    xy_near = xy[near]
    ij = np.floor(xy_near / cell_m).astype(np.int64)
    ij -= ij.min(axis=0)
    shape = tuple(ij.max(axis=0) + 1)
    cell = ij[:, 0] * shape[1] + ij[:, 1]
    in_band = np.abs(hl[near]) < band_m
    # flat cells: with in-band points and no off-band ones (those are vertical: walls)
    flat = (np.bincount(cell[in_band], minlength=shape[0] * shape[1]) > 0) \
        & (np.bincount(cell[~in_band], minlength=shape[0] * shape[1]) == 0)
    comp, _ = ndimage.label(flat.reshape(shape), structure=np.ones((3, 3), dtype=bool))
    point_comp = comp.reshape(-1)[cell]
    seeds = np.unique(point_comp[is_level[near] & (point_comp > 0)])
    if seeds.size == 0:
        return 0.0
    keep = np.zeros(int(comp.max()) + 1, dtype=bool)
    keep[seeds] = True
    return minor_extent_2d(xy_near[keep[point_comp] & in_band])
