"""PointNet++ sampling and grouping indices, computed outside autograd with numba.

Everything here is numpy in, numpy out (no torch), so indices can be computed in a data
pipeline, cached per cloud and collated into torch tensors later (`collate_indices`).

Levels. Level 0 is the input cloud (N points). Set-abstraction level l (1..L) samples
`cfg.npoints[l-1]` centroids from level l-1 by farthest point sampling (FPS) and groups, for
each centroid, `cfg.nsample` level-(l-1) points within `cfg.radii[l-1]` (ball query). Feature
propagation from level l back to level l-1 interpolates from the 3 nearest level-l points
(inverse-distance weights). All indices of level l point into the point array of level l-1.

Validity under transforms. Every index depends only on pairwise Euclidean distances between
the cloud's points (FPS starts at point 0), so a cached `CloudIndices` stays valid under any
rigid motion of the cloud: rotation about the gravity-up axis (`augment.RotateUp`), any other
rotation, translation. (Float rounding may change an exact FPS tie; the result is still a
valid FPS.) It is NOT valid after scaling (the radii are in metres), after removing, adding
or reordering points (RRS, RRNS, RBS, RRPG, Resample), and only approximately after jitter
(RGP: a neighbour near the radius may change sides; harmless for training).

Large levels go through a cell grid (the same result as the brute-force ball query and 3-NN,
faster: benchmarks/nn_ops.py); the first call in a process loads the numba
cache (or compiles once, a few seconds, then caches under __pycache__).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numba import njit

if TYPE_CHECKING:  # pragma: no cover
    import torch

    from simstairs.nn.pointnet2 import PointNet2Config


# --------------------------------------------------------------------------- numba kernels


# The kernels take (N, 3) float32 arrays, split them into contiguous x/y/z columns and keep
# the hot loops branch-free so that LLVM vectorises them (fastmath: SIMD min/max reductions).
# Distances are squared float32. fastmath assumes no inf/NaN: inputs are checked finite and
# "infinity" is the finite _BIG.

_BIG = np.float32(3.0e38)


@njit(cache=True, nogil=True, fastmath=True)
def _fps_kernel(xyz: np.ndarray, m: int, start: int) -> np.ndarray:
    n = xyz.shape[0]
    x = np.ascontiguousarray(xyz[:, 0])
    y = np.ascontiguousarray(xyz[:, 1])
    z = np.ascontiguousarray(xyz[:, 2])
    out = np.empty(m, dtype=np.int64)
    dist = np.full(n, _BIG, dtype=np.float32)
    lanes = 16
    acc = np.empty(lanes, dtype=np.float32)
    nn = (n // lanes) * lanes
    far = start
    for k in range(m):
        out[k] = far
        cx = x[far]
        cy = y[far]
        cz = z[far]
        for i in range(n):  # vectorised update of the distance to the chosen set
            dx = x[i] - cx
            dy = y[i] - cy
            dz = z[i] - cz
            d = dx * dx + dy * dy + dz * dz
            dist[i] = d if d < dist[i] else dist[i]
        for lane in range(lanes):  # vectorised max over `lanes` accumulators
            acc[lane] = np.float32(-1.0)
        for i in range(0, nn, lanes):
            for lane in range(lanes):
                v = dist[i + lane]
                acc[lane] = v if v > acc[lane] else acc[lane]
        best = np.float32(-1.0)
        for lane in range(lanes):
            if acc[lane] > best:
                best = acc[lane]
        for i in range(nn, n):
            if dist[i] > best:
                best = dist[i]
        for i in range(n):  # first index attaining the max
            if dist[i] == best:
                far = i
                break
    return out


@njit(cache=True, nogil=True, fastmath=True)
def _ball_query_kernel(xyz: np.ndarray, centers: np.ndarray, radius: float,
                       nsample: int) -> np.ndarray:
    n = xyz.shape[0]
    m = centers.shape[0]
    x = np.ascontiguousarray(xyz[:, 0])
    y = np.ascontiguousarray(xyz[:, 1])
    z = np.ascontiguousarray(xyz[:, 2])
    r2 = np.float32(radius * radius)
    out = np.zeros((m, nsample), dtype=np.int64)
    d = np.empty(n, dtype=np.float32)
    for c in range(m):
        cx = centers[c, 0]
        cy = centers[c, 1]
        cz = centers[c, 2]
        for i in range(n):  # vectorised distances of the whole row
            dx = x[i] - cx
            dy = y[i] - cy
            dz = z[i] - cz
            d[i] = dx * dx + dy * dy + dz * dz
        cnt = 0
        for i in range(n):  # the first nsample in index order
            if d[i] < r2:
                out[c, cnt] = i
                cnt += 1
                if cnt == nsample:
                    break
        if cnt == 0:
            # no point within the radius (only possible when the centre is not a point of
            # xyz): fall back to the nearest point
            best = _BIG
            for i in range(n):
                if d[i] < best:
                    best = d[i]
                    out[c, 0] = i
            cnt = 1
        first = out[c, 0]
        for k in range(cnt, nsample):
            out[c, k] = first
    return out


@njit(cache=True, nogil=True)
def _cell_sort(pts: np.ndarray, lo: np.ndarray, cell: float, dims: np.ndarray):
    # (start, order): points pts (n, 3) counting-sorted into the cells (`cell` m, dims per
    # axis from lo) of a grid; the points of cell k are order[start[k]:start[k + 1]], in
    # index order (stable). Cell coordinates are clamped to the grid (a point on the box's
    # far face may round to one past it).
    n = pts.shape[0]
    inv = 1.0 / cell
    d0 = dims[0]
    d1 = dims[1]
    d2 = dims[2]
    key = np.empty(n, dtype=np.int64)
    start = np.zeros(d0 * d1 * d2 + 1, dtype=np.int32)
    for i in range(n):
        a = min(max(np.int64((pts[i, 0] - lo[0]) * inv), 0), d0 - 1)
        b = min(max(np.int64((pts[i, 1] - lo[1]) * inv), 0), d1 - 1)
        c = min(max(np.int64((pts[i, 2] - lo[2]) * inv), 0), d2 - 1)
        k = (a * d1 + b) * d2 + c
        key[i] = k
        start[k + 1] += 1
    for k in range(d0 * d1 * d2):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[key[i]]] = i
        fill[key[i]] += 1
    return start, order


@njit(cache=True, nogil=True, fastmath=True)
def _ball_query_grid_kernel(xyz: np.ndarray, centers: np.ndarray, radius: float,
                            nsample: int, lo: np.ndarray, cell: float,
                            dims: np.ndarray) -> np.ndarray:
    # _ball_query_kernel's result through a grid of cells (`cell` >= radius, dims cells per
    # axis from `lo`): a centre's hits lie in the 27 cells around its own. Points are
    # counting-sorted by cell (stable: index order within a cell) and the hits re-sorted by
    # index to keep "the first nsample in index order". Cost ~ M x candidates, not M x N.
    # A row without hits is marked out[c, 0] = -1 (`_ball_query` fills it).
    n = xyz.shape[0]
    m = centers.shape[0]
    x = np.ascontiguousarray(xyz[:, 0])
    y = np.ascontiguousarray(xyz[:, 1])
    z = np.ascontiguousarray(xyz[:, 2])
    r2 = np.float32(radius * radius)
    inv = 1.0 / cell
    d0 = dims[0]
    d1 = dims[1]
    d2 = dims[2]
    start, order = _cell_sort(xyz, lo, cell, dims)
    out = np.zeros((m, nsample), dtype=np.int64)
    buf = np.empty(n, dtype=np.int64)
    for c in range(m):
        cx = centers[c, 0]
        cy = centers[c, 1]
        cz = centers[c, 2]
        ci = np.int64((cx - lo[0]) * inv)
        cj = np.int64((cy - lo[1]) * inv)
        ck = np.int64((cz - lo[2]) * inv)
        cnt = 0
        for a in range(max(ci - 1, 0), min(ci + 2, d0)):
            for b in range(max(cj - 1, 0), min(cj + 2, d1)):
                base = (a * d1 + b) * d2  # cells ck-1..ck+1 of this row: one run of order
                for s in range(start[base + max(ck - 1, 0)], start[base + min(ck + 2, d2)]):
                    i = order[s]
                    dx = x[i] - cx
                    dy = y[i] - cy
                    dz = z[i] - cz
                    if dx * dx + dy * dy + dz * dz < r2:
                        buf[cnt] = i
                        cnt += 1
        if cnt == 0:  # no hit (a centre not of xyz): the caller fills the row
            out[c, 0] = -1
            continue
        if cnt <= 64:  # insertion sort: a few hits, no allocation
            for p in range(1, cnt):
                v = buf[p]
                q = p - 1
                while q >= 0 and buf[q] > v:
                    buf[q + 1] = buf[q]
                    q -= 1
                buf[q + 1] = v
        else:
            buf[:cnt] = np.sort(buf[:cnt])
        cnt = min(cnt, nsample)
        for k in range(cnt):
            out[c, k] = buf[k]
        first = out[c, 0]
        for k in range(cnt, nsample):
            out[c, k] = first
    return out


@njit(cache=True, nogil=True, fastmath=True)
def _three_nn_kernel(unknown: np.ndarray, known: np.ndarray):
    n = unknown.shape[0]
    m = known.shape[0]
    kx = np.ascontiguousarray(known[:, 0])
    ky = np.ascontiguousarray(known[:, 1])
    kz = np.ascontiguousarray(known[:, 2])
    idx = np.zeros((n, 3), dtype=np.int64)
    w = np.zeros((n, 3), dtype=np.float32)
    d = np.empty(m, dtype=np.float32)
    inf = _BIG
    kk = min(3, m)
    for i in range(n):
        ux = unknown[i, 0]
        uy = unknown[i, 1]
        uz = unknown[i, 2]
        for j in range(m):  # vectorised distances of the whole row
            dx = kx[j] - ux
            dy = ky[j] - uy
            dz = kz[j] - uz
            d[j] = dx * dx + dy * dy + dz * dz
        d0 = inf
        d1 = inf
        d2 = inf
        i0 = 0
        i1 = 0
        i2 = 0
        for j in range(m):  # top-3 insertion; the first test rejects almost every j
            dj = d[j]
            if dj < d2:
                if dj < d1:
                    d2 = d1
                    i2 = i1
                    if dj < d0:
                        d1 = d0
                        i1 = i0
                        d0 = dj
                        i0 = j
                    else:
                        d1 = dj
                        i1 = j
                else:
                    d2 = dj
                    i2 = j
        r0 = 1.0 / (np.sqrt(d0) + 1e-8)
        r1 = 1.0 / (np.sqrt(d1) + 1e-8) if kk > 1 else 0.0
        r2 = 1.0 / (np.sqrt(d2) + 1e-8) if kk > 2 else 0.0
        s = r0 + r1 + r2
        idx[i, 0] = i0
        idx[i, 1] = i1 if kk > 1 else i0  # fewer than 3 known points: repeat the nearest
        idx[i, 2] = i2 if kk > 2 else i0  # with weight 0
        w[i, 0] = r0 / s
        w[i, 1] = r1 / s
        w[i, 2] = r2 / s
    return idx, w


@njit(cache=True, nogil=True, fastmath=True)
def _three_nn_grid_kernel(unknown: np.ndarray, known: np.ndarray, lo: np.ndarray,
                          cell: float, dims: np.ndarray):
    # _three_nn_kernel's result through a grid of `cell` cells over the known points: rings
    # of cells (Chebyshev distance r around the query's cell) are searched outward until 3
    # are found and the third is nearer than any point outside the rings searched can be.
    # Ties are broken by the lower index, as the brute force does.
    n = unknown.shape[0]
    m = known.shape[0]
    inv = 1.0 / cell
    d0 = dims[0]
    d1 = dims[1]
    d2 = dims[2]
    start, order = _cell_sort(known, lo, cell, dims)
    kk = min(3, m)
    rmax = max(d0, max(d1, d2))
    idx = np.zeros((n, 3), dtype=np.int64)
    w = np.zeros((n, 3), dtype=np.float32)
    for i in range(n):
        ux = unknown[i, 0]
        uy = unknown[i, 1]
        uz = unknown[i, 2]
        ci = min(max(np.int64((ux - lo[0]) * inv), 0), d0 - 1)
        cj = min(max(np.int64((uy - lo[1]) * inv), 0), d1 - 1)
        ck = min(max(np.int64((uz - lo[2]) * inv), 0), d2 - 1)
        e0 = _BIG
        e1 = _BIG
        e2 = _BIG
        i0 = m
        i1 = m
        i2 = m
        found = 0
        for r in range(rmax + 1):
            for a in range(max(ci - r, 0), min(ci + r + 1, d0)):
                for b in range(max(cj - r, 0), min(cj + r + 1, d1)):
                    inner = abs(a - ci) < r and abs(b - cj) < r
                    step = 2 * r if inner and r > 0 else 1
                    c = ck - r
                    while c <= ck + r:
                        if 0 <= c < d2:
                            base = (a * d1 + b) * d2 + c
                            for s in range(start[base], start[base + 1]):
                                j = order[s]
                                dx = known[j, 0] - ux
                                dy = known[j, 1] - uy
                                dz = known[j, 2] - uz
                                dj = dx * dx + dy * dy + dz * dz
                                found += 1
                                if dj < e2 or (dj == e2 and j < i2):
                                    if dj < e1 or (dj == e1 and j < i1):
                                        e2 = e1
                                        i2 = i1
                                        if dj < e0 or (dj == e0 and j < i0):
                                            e1 = e0
                                            i1 = i0
                                            e0 = dj
                                            i0 = j
                                        else:
                                            e1 = dj
                                            i1 = j
                                    else:
                                        e2 = dj
                                        i2 = j
                        c += step
            if found >= m:
                break
            if found >= 3:
                # least distance from the query to a cell outside the rings searched
                gap = min(ux - lo[0] - (ci - r) * cell, (ci + r + 1) * cell - (ux - lo[0]),
                          uy - lo[1] - (cj - r) * cell, (cj + r + 1) * cell - (uy - lo[1]),
                          uz - lo[2] - (ck - r) * cell, (ck + r + 1) * cell - (uz - lo[2]))
                if gap > 0.0 and e2 <= gap * gap:
                    break
        r0 = 1.0 / (np.sqrt(e0) + 1e-8)
        r1 = 1.0 / (np.sqrt(e1) + 1e-8) if kk > 1 else 0.0
        r2 = 1.0 / (np.sqrt(e2) + 1e-8) if kk > 2 else 0.0
        s = r0 + r1 + r2
        idx[i, 0] = i0
        idx[i, 1] = i1 if kk > 1 else i0
        idx[i, 2] = i2 if kk > 2 else i0
        w[i, 0] = r0 / s
        w[i, 1] = r1 / s
        w[i, 2] = r2 / s
    return idx, w


def _three_nn(unknown: np.ndarray, known: np.ndarray):
    """three_nn on checked float32 arrays: through a grid over the known points
    (`_three_nn_grid_kernel`, the same result) when the brute-force n x m distances would
    cost more (level 0 of the net: 4096 x 1024, ~2.5 ms -> ~1.3 ms here). Cells hold ~1
    known point of a surface spanning the bounding box's two largest sides (the fastest of
    0.25-4 per cell on d455 views), the table at most 2^22 cells."""
    n, m = unknown.shape[0], known.shape[0]
    if n * m < 1 << 18 or m < 3:
        return _three_nn_kernel(unknown, known)
    lo = known.min(axis=0).astype(np.float64)
    ext = known.max(axis=0).astype(np.float64) - lo
    area = max(float(np.sort(ext)[1:].prod()), 1e-12)
    cell, dims = _grid(ext, max(np.sqrt(area / m), float(ext.max()) / 4096.0, 1e-6))
    return _three_nn_grid_kernel(unknown, known, lo, cell, dims)


# --------------------------------------------------------------------------- public numpy API


def _as_xyz(xyz: Any, name: str = "xyz") -> np.ndarray:
    a = np.ascontiguousarray(xyz, dtype=np.float32)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds non-finite coordinates")
    return a


def farthest_point_sample(xyz: np.ndarray, m: int, start: int = 0) -> np.ndarray:
    """(m,) int64 indices into xyz (N, 3) chosen by farthest point sampling from `start`:
    point k is the point farthest from the points 0..k-1 already chosen (first index on
    ties). Needs 1 <= m <= N."""
    a = _as_xyz(xyz)
    n = a.shape[0]
    if not 1 <= m <= n:
        raise ValueError(f"FPS of {m} points needs 1 <= m <= N = {n}")
    if not 0 <= start < n:
        raise ValueError(f"FPS start index {start} out of range [0, {n})")
    return _fps_kernel(a, int(m), int(start))


def ball_query(xyz: np.ndarray, centers: np.ndarray, radius: float, nsample: int) -> np.ndarray:
    """(M, nsample) int64 indices into xyz: for each centre the first `nsample` points (in
    index order) closer than `radius` (strictly); when fewer are found the row is padded
    with the first one found, as the reference PointNet++ implementation does. A centre with
    no point in range (not a point of xyz) gets its nearest point."""
    a = _as_xyz(xyz)
    c = _as_xyz(centers, "centers")
    if radius <= 0 or nsample < 1:
        raise ValueError(f"ball query needs radius > 0 and nsample >= 1, got {radius}, {nsample}")
    if a.shape[0] == 0:
        raise ValueError("ball query on an empty cloud")
    return _ball_query(a, c, float(radius), int(nsample))


def _ball_query(xyz: np.ndarray, centers: np.ndarray, radius: float, nsample: int) -> np.ndarray:
    """ball_query on checked float32 arrays: through a grid (`_ball_query_grid_kernel`, the
    same result) when the brute-force M x N distances would cost more (level 0 of the net:
    4096 x 1024, ~2.5 ms -> ~0.5 ms here). Cells are a hair larger than the radius (float32
    rounding cannot put a hit two cells away), coarser when needed to keep the cell table
    under 2^22 entries."""
    n, m = xyz.shape[0], centers.shape[0]
    if n * m < 1 << 18 or m == 0:
        return _ball_query_kernel(xyz, centers, radius, nsample)
    lo = np.minimum(xyz.min(axis=0), centers.min(axis=0)).astype(np.float64)
    ext = np.maximum(xyz.max(axis=0), centers.max(axis=0)).astype(np.float64) - lo
    cell, dims = _grid(ext, radius * (1.0 + 1e-4))
    out = _ball_query_grid_kernel(xyz, centers, radius, nsample, lo, cell, dims)
    empty = out[:, 0] < 0  # centres with no point in range get their nearest, as brute force
    if empty.any():
        out[empty] = _ball_query_kernel(xyz, np.ascontiguousarray(centers[empty]), radius,
                                        nsample)
    return out


def _grid(ext: np.ndarray, cell: float) -> tuple[float, np.ndarray]:
    """(cell, cells per axis) of a grid over a box of extent ext (3,) m: `cell`, doubled
    until the table holds at most 2^22 cells."""
    while True:
        dims = np.floor(ext / cell).astype(np.int64) + 1
        if float(np.prod(dims.astype(np.float64))) <= 1 << 22:
            return cell, dims
        cell *= 2.0


def three_nn(unknown: np.ndarray, known: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each `unknown` point its 3 nearest `known` points: (n, 3) int64 indices (nearest
    first) and (n, 3) float32 inverse-distance weights 1/(d + 1e-8), normalised to sum 1.
    With fewer than 3 known points the missing slots repeat the nearest with weight 0."""
    u = _as_xyz(unknown, "unknown")
    k = _as_xyz(known, "known")
    if k.shape[0] == 0:
        raise ValueError("three_nn needs at least one known point")
    return _three_nn(u, k)


@dataclass(frozen=True)
class CloudIndices:
    """All sampling/grouping indices of one cloud (numpy; see the module docstring).

    With level sizes M_0 = N (the input), M_1 .. M_L = cfg.npoints, for l = 0 .. L-1:
    fps[l]: (M_{l+1},) int64 the level-(l+1) centroids as indices into level l's points;
    group[l]: (M_{l+1}, nsample) int64 their ball-query neighbours, indices into level l;
    interp_idx[l]: (M_l, 3) int64 each level-l point's 3 nearest level-(l+1) points;
    interp_w[l]: (M_l, 3) float32 their inverse-distance weights (rows sum to 1).
    """

    fps: tuple[np.ndarray, ...]
    group: tuple[np.ndarray, ...]
    interp_idx: tuple[np.ndarray, ...]
    interp_w: tuple[np.ndarray, ...]

    @property
    def num_points(self) -> int:
        """N, the number of input points these indices were computed for."""
        return int(self.interp_idx[0].shape[0])


def _check_cfg(n: int, npoints: Sequence[int], radii: Sequence[float]) -> None:
    if len(npoints) == 0 or len(npoints) != len(radii):
        raise ValueError(f"npoints {list(npoints)} and radii {list(radii)} must be non-empty "
                         "and of equal length")
    prev = n
    for l, m in enumerate(npoints):
        if not 1 <= m <= prev:
            raise ValueError(f"level {l + 1} samples {m} points from {prev}: needs 1 <= "
                             f"npoints[{l}] <= {prev} (the cloud has N = {n} points)")
        prev = m


def compute_indices(xyz: np.ndarray, cfg: "PointNet2Config") -> CloudIndices:
    """All levels' FPS, ball-query and 3-NN indices for one cloud xyz (N, 3) metres under
    `cfg` (npoints, radii, nsample). N must be >= cfg.npoints[0]."""
    pts = _as_xyz(xyz)
    npoints = list(cfg.npoints)
    radii = list(cfg.radii)
    _check_cfg(pts.shape[0], npoints, radii)
    fps, group, iidx, iw = [], [], [], []
    level = pts
    for m, r in zip(npoints, radii):
        sel = _fps_kernel(level, int(m), 0)
        centers = np.ascontiguousarray(level[sel])
        grp = _ball_query(level, centers, float(r), int(cfg.nsample))
        idx, w = _three_nn(level, centers)
        fps.append(sel)
        group.append(grp)
        iidx.append(idx)
        iw.append(w)
        level = centers
    return CloudIndices(tuple(fps), tuple(group), tuple(iidx), tuple(iw))


@dataclass(frozen=True)
class BatchIndices:
    """A batch of CloudIndices as torch tensors with flat (batch-offset) indices, ready for
    `index_select` on (B * M, C) feature rows; all clouds must share N (and the config).

    fps[l]: (B * M_{l+1},) int64; group[l]: (B * M_{l+1} * nsample,) int64;
    interp_idx[l]: (B * M_l * 3,) int64; interp_w[l]: (B, M_l, 3) float32;
    sizes: (N, M_1, ..., M_L); batch: B; nsample.
    """

    fps: tuple["torch.Tensor", ...]
    group: tuple["torch.Tensor", ...]
    interp_idx: tuple["torch.Tensor", ...]
    interp_w: tuple["torch.Tensor", ...]
    sizes: tuple[int, ...]
    batch: int
    nsample: int

    def to(self, device: Any, non_blocking: bool = False) -> "BatchIndices":
        """These indices on `device`."""
        mv = lambda ts: tuple(t.to(device, non_blocking=non_blocking) for t in ts)  # noqa: E731
        return BatchIndices(mv(self.fps), mv(self.group), mv(self.interp_idx), mv(self.interp_w),
                            self.sizes, self.batch, self.nsample)


def collate_indices(items: Sequence[CloudIndices]) -> BatchIndices:
    """Stack per-cloud indices into a BatchIndices (torch, CPU). All must have the same
    sizes (same N and config)."""
    import torch

    items = list(items)
    if not items:
        raise ValueError("collate_indices needs at least one CloudIndices")
    ref = items[0]
    sizes = (ref.num_points,) + tuple(int(f.shape[0]) for f in ref.fps)
    nsample = int(ref.group[0].shape[1])
    for i, it in enumerate(items):
        s = (it.num_points,) + tuple(int(f.shape[0]) for f in it.fps)
        if s != sizes or int(it.group[0].shape[1]) != nsample:
            raise ValueError(f"collate_indices: cloud {i} has level sizes {s} x {it.group[0].shape[1]}"
                             f", cloud 0 has {sizes} x {nsample}; resample clouds to one N")
    b = len(items)
    fps, group, iidx, iw = [], [], [], []
    for l in range(len(sizes) - 1):
        n_prev, m = sizes[l], sizes[l + 1]
        off = (np.arange(b, dtype=np.int64) * n_prev)
        fps.append(torch.from_numpy((np.stack([it.fps[l] for it in items]) + off[:, None]).reshape(-1)))
        group.append(torch.from_numpy(
            (np.stack([it.group[l] for it in items]) + off[:, None, None]).reshape(-1)))
        off_m = (np.arange(b, dtype=np.int64) * m)
        iidx.append(torch.from_numpy(
            (np.stack([it.interp_idx[l] for it in items]) + off_m[:, None, None]).reshape(-1)))
        iw.append(torch.from_numpy(np.ascontiguousarray(np.stack([it.interp_w[l] for it in items]))))
    return BatchIndices(tuple(fps), tuple(group), tuple(iidx), tuple(iw), sizes, b, nsample)


# --------------------------------------------------------------------------- inference helpers


def voxel_select(points: np.ndarray, target: int, rng: np.random.Generator,
                 max_iter: int = 8) -> np.ndarray:
    """Indices of about `target` points spread over `points` (N, 3) by voxel downsampling:
    one random point per occupied voxel, the voxel size tuned (a few passes) so that at least
    `target` voxels are occupied, then a random crop to exactly `target` (sorted indices).
    With N <= target all indices are returned. Much cheaper than FPS (benchmarks/nn_ops.py)."""
    pts = np.asarray(points)
    n = pts.shape[0]
    if n <= target:
        return np.arange(n, dtype=np.int64)
    lo = pts.min(axis=0)
    ext = pts.max(axis=0) - lo
    # a surface cloud fills ~ area / v^2 voxels; start from the bounding box's largest face
    area = max(float(np.sort(ext)[1:].prod()), 1e-9)
    v = np.sqrt(area / target)
    best = None
    for _ in range(max_iter):
        q = np.floor((pts - lo) / v).astype(np.int64)
        dims = q.max(axis=0) + 1
        key = (q[:, 0] * dims[1] + q[:, 1]) * dims[2] + q[:, 2]
        # random representative per voxel: shuffle, then take the first of each key
        perm = rng.permutation(n)
        _, first = np.unique(key[perm], return_index=True)
        reps = perm[first]
        cnt = reps.shape[0]
        if cnt >= target:
            best = reps
            if cnt <= 1.15 * target:
                break
            v *= np.sqrt(cnt / target) * 1.02  # coarser
        else:
            v *= np.sqrt(cnt / target) * 0.97  # finer
    if best is None:  # could not reach target voxels: fill up with random other points
        rest = np.setdiff1d(np.arange(n), reps, assume_unique=False)
        best = np.concatenate([reps, rng.choice(rest, target - cnt, replace=False)])
    sel = rng.choice(best, target, replace=False) if best.shape[0] > target else best
    return np.sort(sel)


def range_select(points: np.ndarray, target: int, rng: np.random.Generator,
                 r_min_m: float = 0.5) -> np.ndarray:
    """Indices (sorted) of `target` of `points` (N, 3), camera-frame metres, drawn without
    replacement with probability proportional to max(range, r_min_m)^2.

    A depth camera's points thin out as 1 / range^2 on a surface, so uniform draws leave a
    far tread a handful of points; range^2 weights even that out in part (d455 val views,
    treads under 100 points: median 31 kept of 4096 vs 24 uniform, 39 voxel_select) at
    ~0.3 ms, where voxel_select needs ~5 ms. Weighted sampling without replacement by
    Efraimidis-Spirakis keys log(u) / w (the largest win).
    With N <= target all indices are returned."""
    pts = np.asarray(points)
    n = pts.shape[0]
    if n <= target:
        return np.arange(n, dtype=np.int64)
    r2 = np.maximum(np.einsum("ij,ij->i", pts, pts, dtype=np.float64), r_min_m ** 2)
    keys = np.log(rng.random(n)) / r2
    return np.sort(np.argpartition(-keys, target - 1)[:target]).astype(np.int64)


@njit(cache=True, nogil=True)
def _pca_normals(pts: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals: the smallest-eigenvalue eigenvector of the covariance of each
    point's neighbours idx (N, k), oriented so n . p <= 0. Closed-form symmetric 3x3 eigen
    solution (trigonometric eigenvalues, eigenvector from the rows' largest cross product):
    one pass instead of numpy's gather + einsum + batched eigh (~10x less time)."""
    n, k = idx.shape
    out = np.empty((n, 3))
    for i in range(n):
        m0 = m1 = m2 = 0.0
        for j in range(k):
            q = idx[i, j]
            m0 += pts[q, 0]
            m1 += pts[q, 1]
            m2 += pts[q, 2]
        m0 /= k
        m1 /= k
        m2 /= k
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        for j in range(k):
            q = idx[i, j]
            d0, d1, d2 = pts[q, 0] - m0, pts[q, 1] - m1, pts[q, 2] - m2
            a00 += d0 * d0
            a01 += d0 * d1
            a02 += d0 * d2
            a11 += d1 * d1
            a12 += d1 * d2
            a22 += d2 * d2
        p1 = a01 * a01 + a02 * a02 + a12 * a12
        if p1 <= 1e-30 * (a00 * a00 + a11 * a11 + a22 * a22 + 1e-300):
            # diagonal: the axis of the smallest variance
            v0, v1, v2 = 0.0, 0.0, 0.0
            if a00 <= a11 and a00 <= a22:
                v0 = 1.0
            elif a11 <= a22:
                v1 = 1.0
            else:
                v2 = 1.0
        else:
            qm = (a00 + a11 + a22) / 3.0
            p2 = (a00 - qm) ** 2 + (a11 - qm) ** 2 + (a22 - qm) ** 2 + 2.0 * p1
            pp = np.sqrt(p2 / 6.0)
            b00, b11, b22 = (a00 - qm) / pp, (a11 - qm) / pp, (a22 - qm) / pp
            b01, b02, b12 = a01 / pp, a02 / pp, a12 / pp
            r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
                       + b02 * (b01 * b12 - b11 * b02))
            r = min(1.0, max(-1.0, r))
            lam = qm + 2.0 * pp * np.cos(np.arccos(r) / 3.0 + 2.0 * np.pi / 3.0)
            # rows of A - lam I; the eigenvector is orthogonal to all of them
            r0 = (a00 - lam, a01, a02)
            r1 = (a01, a11 - lam, a12)
            r2 = (a02, a12, a22 - lam)
            c0 = (r0[1] * r1[2] - r0[2] * r1[1], r0[2] * r1[0] - r0[0] * r1[2],
                  r0[0] * r1[1] - r0[1] * r1[0])
            c1 = (r0[1] * r2[2] - r0[2] * r2[1], r0[2] * r2[0] - r0[0] * r2[2],
                  r0[0] * r2[1] - r0[1] * r2[0])
            c2 = (r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2],
                  r1[0] * r2[1] - r1[1] * r2[0])
            n0 = c0[0] ** 2 + c0[1] ** 2 + c0[2] ** 2
            n1 = c1[0] ** 2 + c1[1] ** 2 + c1[2] ** 2
            n2 = c2[0] ** 2 + c2[1] ** 2 + c2[2] ** 2
            if n0 >= n1 and n0 >= n2:
                v0, v1, v2, nn = c0[0], c0[1], c0[2], n0
            elif n1 >= n2:
                v0, v1, v2, nn = c1[0], c1[1], c1[2], n1
            else:
                v0, v1, v2, nn = c2[0], c2[1], c2[2], n2
            if nn <= 0.0:  # a repeated smallest eigenvalue (collinear points): any axis
                v0, v1, v2, nn = 0.0, 0.0, 1.0, 1.0
            s = 1.0 / np.sqrt(nn)
            v0, v1, v2 = v0 * s, v1 * s, v2 * s
        if v0 * pts[i, 0] + v1 * pts[i, 1] + v2 * pts[i, 2] > 0.0:
            v0, v1, v2 = -v0, -v1, -v2
        out[i, 0], out[i, 1], out[i, 2] = v0, v1, v2
    return out


def estimate_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """(N, 3) float32 unit PCA normals of the k nearest neighbours (scipy cKDTree), oriented
    towards the origin (the camera): n . p <= 0. For `use_normals` nets fed raw points."""
    from scipy.spatial import cKDTree

    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = pts.shape[0]
    if n == 0:
        return np.zeros((0, 3), dtype=np.float32)
    k = max(1, min(k, n))
    _, idx = cKDTree(pts).query(pts, k=k, workers=-1)  # workers: same result, both cores
    return _pca_normals(pts, np.ascontiguousarray(idx.reshape(n, k), dtype=np.int64)
                        ).astype(np.float32)


def normals_and_tree_beside(points: np.ndarray, work, k: int = 16, chunk: int = 256):
    """(work(), normals, tree): `estimate_normals(points, k)` and the KD-tree of the points
    (float64; it also serves a later nearest-neighbour query), computed while the
    calling thread runs `work()` (e.g. compute_indices): a second thread builds the KD-tree
    and queries the neighbours of chunks of points from the front; when work() returns,
    the calling thread takes chunks from the back until they meet, then the PCA. numba and
    cKDTree release the GIL, so on 2 cores the two overlap, whatever their relative cost;
    every point's neighbours are the same query, so the normals are estimate_normals'.
    k = 0: the tree only (normals None). Errors in the second thread are raised here."""
    import threading

    from scipy.spatial import cKDTree

    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = pts.shape[0]
    if n == 0:
        return work(), None if k == 0 else np.zeros((0, 3), dtype=np.float32), None
    k = 0 if k == 0 else max(1, min(k, n))
    idx = np.empty((n, max(k, 1)), dtype=np.int64)
    span = [0, n if k else 0]  # points [span[0], span[1]) not yet taken
    lock = threading.Lock()
    ready = threading.Event()
    box: dict[str, Any] = {}

    def take(front: bool):
        with lock:
            lo, hi = span
            if lo >= hi:
                return None
            if front:
                span[0] = min(lo + chunk, hi)
                return lo, span[0]
            span[1] = max(hi - chunk, lo)
            return span[1], hi

    def run(front: bool) -> None:
        tree = box["tree"]
        while (s := take(front)) is not None:
            idx[s[0]:s[1]] = tree.query(pts[s[0]:s[1]], k=k)[1].reshape(-1, k)

    def second() -> None:
        try:
            box["tree"] = cKDTree(pts)
            ready.set()
            run(True)
        except BaseException as e:  # re-raised in the calling thread
            box["err"] = e
        finally:
            ready.set()

    th = threading.Thread(target=second, daemon=True)
    th.start()
    err: BaseException | None = None
    out = None
    try:
        out = work()
    except BaseException as e:  # raised below, once the second thread has stopped
        err = e
    ready.wait()
    if err is None and "tree" in box and "err" not in box:
        try:
            run(False)
        except BaseException as e:
            err = e
    th.join()
    if err is not None:
        if "err" in box:
            err.add_note(f"the second thread failed too: {box['err']!r}")
        raise err
    if "err" in box:
        raise box["err"]
    if k == 0:
        return out, None, box["tree"]
    return out, _pca_normals(pts, idx).astype(np.float32), box["tree"]
