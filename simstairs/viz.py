"""PNG figures (matplotlib with the Agg backend; no display needed)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def save_rgb(path: str | os.PathLike, img: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 image as PNG (atomically)."""
    from PIL import Image

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.png")
    Image.fromarray(np.asarray(img, dtype=np.uint8)).save(tmp)
    os.replace(tmp, path)
    return path


CLASS_COLORS = {0: "#9e9e9e", 1: "#8d6e63", 2: "#43a047", 3: "#1e88e5", 4: "#fb8c00"}
CLASS_LABELS = {0: "other", 1: "floor/landing", 2: "tread", 3: "riser", 4: "side"}


def _figure(ncols: int, width: float = 6.0, height: float = 4.2, three_d: tuple[int, ...] = ()):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(width * ncols, height), dpi=100)
    axes = [fig.add_subplot(1, ncols, i + 1, projection="3d" if i in three_d else None)
            for i in range(ncols)]
    return fig, axes


def save_figure(fig, path) -> Path:
    """Write a matplotlib figure as PNG atomically (temporary name, then rename) and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.png")
    fig.tight_layout()
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def _step_colors(step: np.ndarray) -> np.ndarray:
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    cols = np.array([cmap((s - 1) % 20) for s in step])
    cols[step == 0] = (0.8, 0.8, 0.8, 1.0)
    return cols


def view_cloud(path, cloud, title: str = "") -> Path:
    """PNG: noisy depth image; the cloud in the image plane coloured by class with the truth
    visible-tread centres and normals; a 3D view coloured by step with the same truth."""
    fig, (a0, a1, a2) = _figure(3, three_d=(2,))
    intr = cloud.intr
    if cloud.depth_mm is not None:
        d = cloud.depth_mm.astype(float) / 1000.0
        im = a0.imshow(np.where(d > 0, d, np.nan), cmap="turbo")
        fig.colorbar(im, ax=a0, fraction=0.03, label="depth (m), white = invalid")
        a0.set_title("noisy depth")
    else:
        a0.text(0.5, 0.5, "no depth image stored", ha="center")
    u, v = cloud.pixels[:, 0], cloud.pixels[:, 1]
    for c, col in CLASS_COLORS.items():
        m = cloud.cls == c
        if m.any():
            a1.scatter(u[m], v[m], s=0.6, c=col, label=f"{CLASS_LABELS[c]} ({m.sum()})")
    vis = np.flatnonzero(cloud.visible_count > 0)

    def project(p):
        return intr.fx * p[..., 0] / p[..., 2] + intr.cx, intr.fy * p[..., 1] / p[..., 2] + intr.cy

    for j in vis:
        c = cloud.visible_center[j]
        n = cloud.truth.tread_normal[j]
        pu, pv = project(c)
        qu, qv = project(c + 0.15 * n)
        a1.plot([pu, qu], [pv, qv], "r-", lw=1.5)
        a1.plot(pu, pv, "r+", ms=8)
        a1.annotate(str(j + 1), (pu, pv), color="r", fontsize=8)
    a1.set_xlim(0, intr.width)
    a1.set_ylim(intr.height, 0)
    a1.set_aspect("equal")
    a1.legend(loc="lower left", fontsize=7, markerscale=8)
    a1.set_title("classes; truth visible centres + normals (red)")
    p = cloud.points
    a2.scatter(p[:, 0], p[:, 2], -p[:, 1], s=0.3, c=_step_colors(cloud.step))
    for j in vis:
        c, n = cloud.visible_center[j], 0.15 * cloud.truth.tread_normal[j]
        a2.quiver(c[0], c[2], -c[1], n[0], n[2], -n[1], color="r")
    a2.set_xlabel("x (m)")
    a2.set_ylabel("z forward (m)")
    a2.set_zlabel("-y up (m)")
    a2.set_title("coloured by step (grey = 0)")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


#: the neighbourhood (m) kept around the labelled treads in the framed panels
FRAME_MARGIN_M = 0.4


def _framed(q: np.ndarray, lab: np.ndarray, margin: float = FRAME_MARGIN_M) -> np.ndarray:
    """(N,) bool: the points of q (N, 3) inside the labelled treads' box (their 1st-99th
    percentiles per axis) grown by `margin`; every point when fewer than 3 are labelled."""
    t = q[lab > 0]
    if len(t) < 3:
        return np.ones(len(q), dtype=bool)
    lo, hi = np.percentile(t, [1.0, 99.0], axis=0)
    return ((q >= lo - margin) & (q <= hi + margin)).all(axis=1)


def plot_model(path, points: np.ndarray, labels: np.ndarray, model, title: str = "") -> Path:
    """PNG of a modeled cloud in three panels: the whole cloud from above (coloured by label,
    the framed region outlined), a 3D view of the treads and their neighbourhood (fitted
    treads coloured by label, centres and normals), and the side profile of the same region
    in the corrected frame with h and d."""
    fig, (a2, a0, a1) = _figure(3, width=5.5, height=5.0, three_d=(1,))
    p = np.asarray(points, float)
    lab = np.asarray(labels)
    rng = np.random.default_rng(0)
    show = rng.choice(len(p), size=min(len(p), 15000), replace=False) if len(p) else \
        np.zeros(0, dtype=np.int64)
    cols = _step_colors(lab[show])
    R = np.asarray(model.R)
    q = p @ R.T
    near = _framed(q, lab)  # framed in the corrected frame: the box follows the flight
    a2.scatter(p[show, 0], p[show, 2], s=0.3, c=cols)
    if len(p) and not near.all():
        f = p[near]
        lo, hi = f.min(axis=0), f.max(axis=0)
        a2.plot([lo[0], hi[0], hi[0], lo[0], lo[0]], [lo[2], lo[2], hi[2], hi[2], lo[2]], "k--",
                lw=0.8)
    a2.set_aspect("equal", adjustable="datalim")
    a2.set_xlabel("x (m)")
    a2.set_ylabel("z, forward (m)")
    a2.set_title(f"whole cloud from above ({len(p)} points), dashed: the region shown")
    sel = show[near[show]]
    cs = _step_colors(lab[sel])
    a0.scatter(p[sel, 0], p[sel, 2], -p[sel, 1], s=0.6, c=cs)
    for tr in model.treads:
        c, n = np.asarray(tr.center), 0.2 * np.asarray(tr.normal)
        a0.scatter([c[0]], [c[2]], [-c[1]], c="r", s=25)
        a0.quiver(c[0], c[2], -c[1], n[0], n[2], -n[1], color="r")
    a0.set_xlabel("x")
    a0.set_ylabel("z")
    a0.set_zlabel("-y")
    a0.set_title(f"{model.num_treads} treads (colour = label), centres + normals")
    a1.scatter(q[sel, 2], -q[sel, 1], s=0.6, c=cs)
    for tr, cc in zip(model.treads, np.asarray(model.centers_corrected).reshape(-1, 3)):
        a1.plot(cc[2], -cc[1], "r+", ms=10)
        a1.annotate(str(tr.index), (cc[2], -cc[1]), color="r")
    a1.set_aspect("equal", adjustable="datalim")
    a1.set_xlabel("corrected z, forward (m)")
    a1.set_ylabel("corrected -y, up (m)")
    h, d = model.step_height_m, model.step_depth_m
    hd = (f"h = {1000 * h:.1f} mm, d = {1000 * d:.1f} mm" if h is not None and d is not None
          else model.reason or "h, d undefined")
    a1.set_title(f"side profile ({model.correction_method}): {hd}")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)
