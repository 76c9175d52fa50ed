"""Real vs simulated statistics: distances (`compare`, `score`), plots (`plot_stats`,
`plot_depths`) and the written report (`write_report`: realism.json + PNGs).

    dist = compare(real_stats, sim_stats)      # cloud_stats dicts (simstairs.sim2real.stats)
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from simstairs.viz import save_figure

__all__ = ["compare", "plot_depths", "plot_stats", "score", "write_report"]


# ---------------------------------------------------------------------------------------------
# Distances

CURVES = ("plane_noise_m", "plane_residual_m", "local_noise_m", "normal_err_deg",
          "density_pts_m2", "hole_fraction_by_range", "invalid_fraction_by_range")
# floor added to both values of a curve before the log ratio (fractions can be 0)
CURVE_EPS = {"hole_fraction_by_range": 0.002, "invalid_fraction_by_range": 0.002}
SCALARS = ("invalid_fraction", "hole_fraction", "edge_fraction", "flying_fraction",
           "flying_per_edge", "mean_hole_px")


def _curve(s: Mapping[str, Any], key: str):
    if key in ("local_noise_m", "hole_fraction_by_range", "invalid_fraction_by_range"):
        o = s.get("organized")
        return None if o is None else o[key]
    return s.get(key)


def _curve_dist(a, b, eps: float = 0.0) -> dict[str, Any]:
    if a is None or b is None:
        return {"bins": 0, "log_ratio_mean": None, "log_ratio_rms": None}
    lr = [math.log((y + eps) / (x + eps)) for x, y in zip(a, b)
          if x is not None and y is not None and x + eps > 0 and y + eps > 0]
    if not lr:
        return {"bins": 0, "log_ratio_mean": None, "log_ratio_rms": None}
    return {"bins": len(lr), "log_ratio_mean": float(np.mean(lr)),
            "log_ratio_rms": float(np.sqrt(np.mean(np.square(lr))))}


def _hist_dist(ca, cb, edges) -> dict[str, Any]:
    if ca is None or cb is None or sum(ca) == 0 or sum(cb) == 0:
        return {"emd": None, "tv": None}
    pa = np.asarray(ca, float) / sum(ca)
    pb = np.asarray(cb, float) / sum(cb)
    w = np.diff(np.asarray(edges, float))
    emd = float(np.sum(np.abs(np.cumsum(pa) - np.cumsum(pb))[:-1] * 0.5 * (w[:-1] + w[1:])))
    return {"emd": emd, "tv": float(0.5 * np.abs(pa - pb).sum())}


def compare(real_stats: Mapping[str, Any], sim_stats: Mapping[str, Any]) -> dict[str, Any]:
    """Distances between two statistics dicts (sim relative to real).

    Curves (per range bin, bins where both have data): log_ratio_mean (signed bias of
    log(sim / real)) and log_ratio_rms. Histograms: earth mover's distance (in the bin unit:
    degrees, metres) and total variation of the normalised histograms. Scalars: real, sim,
    diff (sim - real) and log_ratio (with a small floor). `score`: see `score`.
    """
    for name, s in (("real_stats", real_stats), ("sim_stats", sim_stats)):
        if not isinstance(s, Mapping) or "range_bins_m" not in s:
            raise ValueError(f"{name} must be a cloud_stats dict")
    if list(real_stats["range_bins_m"]) != list(sim_stats["range_bins_m"]):
        raise ValueError("compare: real and sim statistics use different range_bins_m")
    out: dict[str, Any] = {}
    for k in CURVES:
        out[k] = _curve_dist(_curve(real_stats, k), _curve(sim_stats, k), CURVE_EPS.get(k, 0.0))
    out["normal_angle_hist"] = _hist_dist(real_stats.get("normal_angle_counts"),
                                          sim_stats.get("normal_angle_counts"),
                                          real_stats["normal_angle_edges_deg"])
    out["range_hist"] = _hist_dist(real_stats.get("range_counts"), sim_stats.get("range_counts"),
                                   real_stats["range_bins_m"])
    ro, so = real_stats.get("organized"), sim_stats.get("organized")
    for k in SCALARS:
        if ro is None or so is None:
            out[k] = None
            continue
        a, b = float(ro[k]), float(so[k])
        eps = 1.0 if k == "mean_hole_px" else 1e-3
        out[k] = {"real": a, "sim": b, "diff": b - a,
                  "log_ratio": math.log((b + eps) / (a + eps))}
    out["score"] = score(out)
    return out


# weights of the terms of `score` (curve log-ratio RMS, scalar log ratios, histogram TV)
SCORE_WEIGHTS = {"plane_noise_m": 1.0, "local_noise_m": 1.0, "normal_err_deg": 0.5,
                 "hole_fraction": 0.5, "flying_per_edge": 0.25, "normal_angle_hist": 0.5}


def score(dist: Mapping[str, Any], weights: Mapping[str, float] | None = None) -> float:
    """One number for a `compare` result: the weighted sum of the squared terms in
    `weights` (curves: log_ratio_rms; scalars: log_ratio; histograms: tv) that are available.
    0 is a perfect match."""
    w = SCORE_WEIGHTS if weights is None else weights
    tot = 0.0
    for k, wk in w.items():
        d = dist.get(k)
        if d is None:
            continue
        v = d.get("log_ratio_rms", d.get("log_ratio", d.get("tv")))
        if v is None:
            continue
        tot += wk * float(v) ** 2
    return float(tot)


# ---------------------------------------------------------------------------------------------
# Plots


def _fig(nrows: int, ncols: int, w: float = 4.2, h: float = 3.3):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), dpi=90, squeeze=False)
    return fig, axes.ravel()


def plot_stats(path, series: Mapping[str, Mapping[str, Any]], title: str = "") -> Path:
    """One multi-panel PNG of several statistics dicts side by side (label -> stats)."""
    if not series:
        raise ValueError("plot_stats: no series")
    fig, ax = _fig(2, 5, 3.8, 3.2)
    first = next(iter(series.values()))
    edges = np.asarray(first["range_bins_m"], float)
    mid = 0.5 * (edges[:-1] + edges[1:])
    panels = [("plane_noise_m", "plane depth noise (mm)", 1000.0, True),
              ("local_noise_m", "local (pixel) depth noise (mm)", 1000.0, True),
              ("plane_residual_m", "plane residual RMS (mm)", 1000.0, True),
              ("normal_err_deg", "normal error on planes (deg)", 1.0, False),
              ("density_pts_m2", "density on planes (pts/m^2)", 1.0, True),
              ("hole_fraction_by_range", "hole fraction (by nearest depth)", 1.0, False),
              ("invalid_fraction_by_range", "invalid fraction (by nearest depth)", 1.0, False)]
    markers = "osd^v<>"
    for i, (key, lab, sc, logy) in enumerate(panels):
        a = ax[i]
        for j, (name, s) in enumerate(series.items()):
            v = _curve(s, key)
            if v is None:
                continue
            y = np.array([np.nan if x is None else x * sc for x in v])
            a.plot(mid, y, marker=markers[j % len(markers)], label=name)
        a.set_xlabel("range (m)")
        a.set_title(lab, fontsize=9)
        if logy and a.has_data():
            a.set_yscale("log")
        a.grid(alpha=0.3)
    a = ax[0]
    a.legend(fontsize=7)
    # normal-angle histogram
    a = ax[7]
    for j, (name, s) in enumerate(series.items()):
        c = s.get("normal_angle_counts")
        if c is None or sum(c) == 0:
            continue
        e = np.asarray(s["normal_angle_edges_deg"])
        a.step(0.5 * (e[:-1] + e[1:]), np.asarray(c) / sum(c), where="mid", label=name)
    a.set_title("angle normal - up (fraction)", fontsize=9)
    a.set_xlabel("deg")
    a.grid(alpha=0.3)
    # range histogram
    a = ax[8]
    for j, (name, s) in enumerate(series.items()):
        c = np.asarray(s["range_counts"], float)
        if c.sum() > 0:
            a.step(mid, c / c.sum(), where="mid", label=name)
    a.set_title("range distribution (fraction)", fontsize=9)
    a.set_xlabel("range (m)")
    a.grid(alpha=0.3)
    # scalars
    a = ax[9]
    keys = ["invalid_fraction", "hole_fraction", "edge_fraction", "flying_fraction",
            "flying_per_edge"]
    n = len(series)
    x = np.arange(len(keys))
    for j, (name, s) in enumerate(series.items()):
        o = s.get("organized")
        if o is None:
            continue
        a.bar(x + (j - (n - 1) / 2) * 0.8 / n, [o[k] for k in keys], width=0.8 / n, label=name)
    a.set_xticks(x)
    a.set_xticklabels([k.replace("_fraction", "").replace("_", "\n") for k in keys], fontsize=7)
    a.set_title("image statistics (fractions)", fontsize=9)
    a.grid(alpha=0.3, axis="y")
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def plot_depths(path, images: Mapping[str, np.ndarray], vmax: float | None = None) -> Path:
    """PNG of depth images side by side (metres; invalid pixels black)."""
    if not images:
        raise ValueError("plot_depths: no images")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(images)
    fig, ax = plt.subplots(1, n, figsize=(3.6 * n + 0.8, 3.4), dpi=90, squeeze=False,
                           layout="constrained")
    ax = ax.ravel()
    vals = [np.asarray(d)[np.asarray(d) > 0] for d in images.values()]
    if vmax is None:
        vmax = max((float(np.percentile(v, 98)) for v in vals if v.size), default=1.0)
    cmap = matplotlib.colormaps["turbo"].with_extremes(bad="black")
    im = None
    for a, (name, d) in zip(ax, images.items()):
        d = np.asarray(d, float)
        im = a.imshow(np.where(d > 0, d, np.nan), cmap=cmap, vmin=0.0, vmax=vmax)
        a.set_title(name, fontsize=9)
        a.axis("off")
    fig.colorbar(im, ax=list(ax), shrink=0.8, label="depth (m)")
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------------------------------
# Reports


def write_report(out, real_stats: Mapping[str, Any], sim_stats: Mapping[str, Any],
                 meta: Mapping[str, Any] | None = None, *, real_depth=None, sim_depth=None,
                 plots: bool = True, sim_label: str = "sim", title: str = "") -> dict[str, Path]:
    """Write `out`/realism.json ({"real", "sim", "distances", **meta}) and, with `plots`,
    realism.png (every statistic, real vs sim) and depth.png (one real and one simulated
    depth image, when given). Returns the paths written."""
    from simstairs.io.files import ensure_out_dir, write_json

    out = ensure_out_dir(out)
    dist = compare(real_stats, sim_stats)
    doc = {**(meta or {}), "real": dict(real_stats), "sim": dict(sim_stats), "distances": dist}
    paths = {"json": write_json(out / "realism.json", doc)}
    if plots:
        paths["png"] = plot_stats(out / "realism.png", {"real": real_stats, sim_label: sim_stats},
                                  title=title or f"real vs {sim_label}: score {dist['score']:.3f}")
        imgs = {k: v for k, v in (("real", real_depth), (sim_label, sim_depth)) if v is not None}
        if imgs:
            paths["depth_png"] = plot_depths(out / "depth.png", imgs)
    return paths
