"""Stair modeling on clouds the simulator did not make, run by hand:

    python3 benchmarks/independent.py [--views 60] [--seeds 0 1] [--segmenters oracle baseline]
                                      [--exact] [--out runs/independent.json]

The clouds come from `simstairs.testing.boxcast`: box staircases over building-code ranges
(3-8 risers, open risers, walls, nosings, tread thickness), three pinhole cameras unlike the
D455 in resolution, field of view and noise, robot views ascending and descending. Each
view is segmented and modelled in two settings: `cloud_only` (the cloud alone) and `up`
(the exact gravity up and the camera's height). Prints, per segmenter and setting: the share
of views with an answer, the share within 6 mm (rise) and 12 mm (going) of the truth, the
median and mean errors over the answered views, and the share more than 20 mm off. `--exact`
casts without noise.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # also runs from a bare checkout
from simstairs.modeling import model_stairs  # noqa: E402
from simstairs.segmenters import get_segmenter  # noqa: E402
from simstairs.testing.boxcast import (CAMERAS, box_cloud, random_box_stair,  # noqa: E402
                                       random_box_view)

SETTINGS = ("cloud_only", "up")
MIN_VISIBLE_POINTS = 50  # a tread with fewer points in view is not counted visible


def run_views(seed: int, views: int, segmenters: list[str], noise: bool = True) -> list[dict]:
    """One row per (view, segmenter, setting): truth, errors (m) or None without a model."""
    segs = {name: get_segmenter(name) for name in segmenters}
    rows = []
    for i in tqdm(range(views), desc=f"seed {seed}", leave=False):
        rng = np.random.default_rng([seed, i])
        stair = random_box_stair(rng)
        cam = CAMERAS[int(rng.integers(len(CAMERAS)))]
        view = random_box_view(stair, rng)
        c = box_cloud(stair, cam, view, rng, noise=noise)
        counts = np.bincount(c.labels)[1:]
        visible = int((counts >= MIN_VISIBLE_POINTS).sum())
        for name, seg in segs.items():
            for setting in SETTINGS:
                up = c.up if setting == "up" else None
                cam_h = c.cam_height_m if setting == "up" else None
                r = np.random.default_rng([seed, i, 7])
                pred = seg(c.points, up=up, labels=c.labels, rng=r, cam_height_m=cam_h)
                m = model_stairs(c.points, pred, up=up, rng=r, camera_frame=True,
                                 cam_height_m=cam_h)
                he = None if m.step_height_m is None else abs(m.step_height_m - stair.rise_m)
                de = None if m.step_depth_m is None else abs(m.step_depth_m - stair.going_m)
                rows.append({"seed": seed, "view": i, "segmenter": name, "setting": setting,
                             "camera": cam.name, "approach": view.approach,
                             "open_risers": stair.open_risers, "rise_m": stair.rise_m,
                             "going_m": stair.going_m, "visible_steps": visible,
                             "h_m": m.step_height_m, "d_m": m.step_depth_m,
                             "he_m": he, "de_m": de, "reason": m.reason})
    return rows


def summarise(rows: list[dict]) -> list[str]:
    """Markdown table per segmenter and setting (views with >= 2 visible treads, each >= MIN_VISIBLE_POINTS points)."""
    out = ["| segmenter | setting | views | answered % | within 6/12 mm % | median HE / DE mm "
           "| mean HE / DE mm | >20 mm off % |", "|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r["segmenter"], r["setting"]) for r in rows})
    for seg, setting in keys:
        sel = [r for r in rows if r["segmenter"] == seg and r["setting"] == setting
               and r["visible_steps"] >= 2]
        ans = [r for r in sel if r["he_m"] is not None and r["de_m"] is not None]
        if not sel:
            continue
        good = sum(r["he_m"] <= 0.006 and r["de_m"] <= 0.012 for r in ans)
        off = sum(max(r["he_m"], r["de_m"]) > 0.02 for r in ans) + len(sel) - len(ans)
        he = np.array([r["he_m"] for r in ans]) * 1e3
        de = np.array([r["de_m"] for r in ans]) * 1e3
        med = f"{np.median(he):.1f} / {np.median(de):.1f}" if ans else "-"
        mean = f"{he.mean():.1f} / {de.mean():.1f}" if ans else "-"
        out.append(f"| {seg} | {setting} | {len(sel)} | {100 * len(ans) / len(sel):.0f} | "
                   f"{100 * good / len(sel):.0f} | {med} | {mean} | {100 * off / len(sel):.0f} |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=60)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--segmenters", nargs="+", default=["oracle", "baseline"])
    ap.add_argument("--exact", action="store_true", help="cast without noise")
    ap.add_argument("--out", default="", help="also write the rows as JSON here")
    a = ap.parse_args(argv)
    rows = [r for s in a.seeds for r in run_views(s, a.views, a.segmenters, not a.exact)]
    print(f"independent box-stair clouds: seeds {a.seeds}, {a.views} views each, "
          f"{'exact' if a.exact else 'noisy'}; views with >= 2 visible treads")
    print("\n".join(summarise(rows)))
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
