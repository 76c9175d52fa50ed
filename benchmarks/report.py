"""The results tables of docs/results.md, regenerated from the data (run by hand):

    python benchmarks/report.py --dataset runs/data/test_d455 --dataset runs/data/test_kinect_v1 \
        [--segmenters oracle baseline pointnet2] [--repeats 5] [--out docs/results.md]

Runs `simstairs eval` (both settings, eval seeds 0 .. repeats-1 pooled) for each segmenter on
each dataset and writes one dated table per setting, naming the commit (with "+dirty" when the
working tree differs from it), the datasets with their generation seeds and sensors, the eval
seeds and the machine, between the markers `<!-- report:begin -->` and `<!-- report:end -->`
of `--out` (appended when the file has none). The rest of the file is left as it is.
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # also runs from a bare checkout
from benchmarks.readers import cpu_name  # noqa: E402
from simstairs.dataset.store import SimDataset  # noqa: E402
from simstairs.eval.evaluate import EvalConfig, evaluate  # noqa: E402

BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"
ROOT = Path(__file__).resolve().parents[1]
COLS = [("DE_m", "DE mm", 1000.0), ("HE_m", "HE mm", 1000.0), ("FP_pct", "FP %", 1.0),
        ("FN_pct", "FN %", 1.0), ("CPE_visible_m", "CPE mm", 1000.0)]


def commit() -> str:
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    rev = git("rev-parse", "--short", "HEAD") or "unknown"
    return rev + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def describe(path: str, frames: list[dict]) -> str:
    """One line on a dataset: its size, generation seed and the cameras its frames name."""
    ds = SimDataset(path)
    sensors = sorted({f["sensor"] for f in frames})
    return f"`{Path(path).name}`: {len(ds)} frames, generation seed {ds[0].meta.get('seed')}, " \
           f"sensor {', '.join(sensors)}"


def tables(datasets: list[str], segmenters: list[str], repeats: int, rev: str) -> str:
    rows: dict[str, list[str]] = {"imu": [], "cloud_only": []}
    about: dict[str, str] = {}
    for seg in segmenters:
        for path in datasets:
            res = evaluate(EvalConfig(dataset=[path], segmenter=seg, repeats=repeats,
                                      progress=False))
            about.setdefault(path, describe(path, res["frames"]))
            for setting in rows:
                a = res["groups"][f"{setting} | {Path(path).name}"]
                cells = ["-" if a.get(k) is None else f"{s * a[k]:.1f}" for k, _, s in COLS]
                rows[setting].append(f"| {seg} | {Path(path).name} | {a['num_frames']} | "
                                     + " | ".join(cells) + " |")
    day = datetime.date.today().isoformat()
    seeds = "eval seed 0" if repeats == 1 else f"eval seeds 0-{repeats - 1} pooled"
    out = [f"Written by `python benchmarks/report.py` on {day}, commit {rev}, "
           f"{cpu_name()}; {seeds}. Data:", ""]
    out += [f"- {about[p]}" for p in datasets]
    head = "| segmenter | dataset | frames | " + " | ".join(c for _, c, _ in COLS) + " |"
    for setting, lines in rows.items():
        what = ("the sample's up with a 1 deg IMU error and the camera height"
                if setting == "imu" else "the camera cloud alone")
        out += ["", f"### {setting} ({what}), {day}", "", head,
                "|---|---|---:|" + "---:|" * len(COLS), *lines]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", action="append", required=True)
    ap.add_argument("--segmenters", nargs="+", default=["oracle", "baseline", "pointnet2"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "docs" / "results.md"))
    args = ap.parse_args()
    rev = commit()  # before the runs: the code they ran
    body = tables(args.dataset, args.segmenters, args.repeats, rev)
    path = Path(args.out)
    text = path.read_text() if path.exists() else "# Results\n"
    block = f"{BEGIN}\n{body}\n{END}"
    if BEGIN in text and END in text:
        pre, rest = text.split(BEGIN, 1)
        text = pre + block + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    path.write_text(text)
    print(body)


if __name__ == "__main__":
    main()
