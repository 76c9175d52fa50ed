"""Training of the PointNet++ tread segmenter (`simstairs train`).

Data are a weighted list of sources (our synthetic dataset folders / shards, and labeled real
clouds in our format or the paper's TXT), so simulation and real data mix by weight. Each
epoch draws `samples_per_epoch` clouds from the training split by source weight (seeded by
epoch, so a resumed run draws the same clouds), augments them (simstairs.nn.augment), resamples
to the net's input size, computes the sampling/grouping indices outside autograd and steps
AdamW with a warm-up + cosine schedule on the CE or CSCE loss. Checkpoints (`last.pt`,
`best.pt`) hold the resolved config; `log.csv` and `curves.png` show the run.
"""

from __future__ import annotations

import csv
import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from simstairs.nn.augment import PointSample, build_augmentations, paper_augmentations
from simstairs.nn.loss import csce_loss
from simstairs.nn.ops import collate_indices, compute_indices, estimate_normals
from simstairs.nn.pointnet2 import (PointNet2Config, PointNet2Seg, load_checkpoint,
                                    resolve_device, save_checkpoint, select_input, tread_model,
                                    up_alignment)
from simstairs.validation import check_int, check_number


@dataclass
class SourceConfig:
    """One data source: a dataset folder / shard (ours), a .txt (paper format) / .ply file or a
    folder of them; `weight` is its share of each epoch's draws."""

    path: str = "dataset"
    weight: float = 1.0
    #: optional cap on the clouds taken from this source (0 = all)
    max_samples: int = 0
    #: use an incomplete dataset folder (missing shards, no manifest); else it is an error
    allow_partial: bool = False


@dataclass
class DataConfig:
    sources: list[SourceConfig] = field(default_factory=lambda: [SourceConfig()])
    #: fraction of every source held out for validation (a fixed, seeded split)
    val_fraction: float = 0.1
    samples_per_epoch: int = 512
    #: treads with fewer points than this in a cloud are labelled non-step (0: off), as the
    #: paper labels ambiguous steps and as eval's truth counts a tread (from 30 points), so
    #: that 10-29-point far treads are not learnt as tread (an FP in eval); as a fine-tune of
    #: the shipped net it did not help (README, "Shipped checkpoint")
    min_tread_points: int = 0
    #: what is a tread for training: "step" (the paper labels: the treads ahead of the robot;
    #: its own tread and those behind it are non-step) or "class" (also the tread-class
    #: points of step 0 of a synthetic training cloud, as one extra step number; validation
    #: keeps the paper labels). "class" needs model.order=height: `order_by_height` finds
    #: the robot's own tread and the ones behind it from geometry, so the net need only
    #: learn what a tread looks like. Real sources (no classes) keep their labels. As a
    #: fine-tune of the shipped net: fewer missed treads, more false ones, not kept
    #: (README, "Shipped checkpoint").
    tread_labels: str = "step"


TREAD_LABELS = ("step", "class")


@dataclass
class OptimConfig:
    epochs: int = 20
    batch_size: int = 8
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup_epochs: float = 1.0
    #: "ce" or "csce" (the paper's curvature-suppression CE from `csce_switch_epoch` on)
    loss: str = "csce"
    csce_switch_epoch: int = 5
    csce_lambda: float = 1.0
    device: str = "auto"
    threads: int = 2
    #: validate with the full modeling metrics every this many epochs (0: only at the end)
    val_every: int = 1
    #: CE class weights from the training labels: "sqrt_inverse" (w_c = sqrt(f_max / f_c)
    #: clipped to [1, 10], so the most frequent class, non-step, has weight 1) or "none".
    #: Step points are a few percent of a robot's view (the floor dominates): unweighted CE
    #: first collapses to class 0 and needs many more steps to leave it.
    class_weighting: str = "sqrt_inverse"
    #: extra CE weight on the points of treads with few points in the net's input: a tread
    #: with n < small_tread_points points weighs min(small_tread_boost,
    #: sqrt(small_tread_points / n)) per point (1.0: off). Far treads hold 30-60 of the
    #: 4096 points and are most of what the net misses (README, "where it fails").
    small_tread_boost: float = 1.0
    small_tread_points: int = 200
    #: gamma of a focal factor (1 - q)^gamma on each point's CE, q the probability of its true
    #: class (simstairs.nn.loss; 0: plain CE): weighs the points the net gets wrong, on both
    #: sides (missed far treads, and landing strips or stair sides called tread)
    focal_gamma: float = 0.0


@dataclass
class TrainConfig:
    """`simstairs train` (structured-config schema; groups model/train/augment/data)."""

    #: default = conf/model/tread.yaml: tread vs non-step from xyz + estimated normals,
    #: order from heights (the paper's 17-way order labels: model=lite)
    model: PointNet2Config = field(default_factory=tread_model)
    train: OptimConfig = field(default_factory=OptimConfig)
    #: augmentations in order, e.g. [{name: rrs, prob: 0.5}, {name: rgp, sigma_m: 0.003}];
    #: default: the paper's five + a yaw about up (= conf/augment/paper.yaml)
    augment: list[dict[str, Any]] = field(default_factory=lambda: [
        a for a in paper_augmentations() if a["name"] != "resample"])
    data: DataConfig = field(default_factory=DataConfig)
    out: str = "runs/train"
    seed: int = 0
    #: continue from out/last.pt when it exists
    resume: bool = True
    #: start (a fresh run) from this checkpoint's weights, e.g. to fine-tune the shipped
    #: net on new data or another `model.sampling`; the layers must match model=... ("":
    #: random init). A resumed run takes out/last.pt instead.
    init: str = ""
    progress: bool = True


@dataclass(frozen=True)
class Cloud:
    """A training cloud: points (N,3) float32 camera frame, labels (N,) paper labels,
    cls (N,) uint8 or None, normals (N,3) float32 or None, up (3,), source index."""

    points: np.ndarray
    labels: np.ndarray
    cls: np.ndarray | None
    normals: np.ndarray | None
    up: np.ndarray
    source: int


def _load_source(i: int, src: SourceConfig) -> list[Cloud]:
    from simstairs.io import read_cloud
    from simstairs.dataset.store import SimDataset

    p = Path(src.path)
    out: list[Cloud] = []
    if p.is_dir() and any(p.glob("shard-*.npz")) or p.suffix == ".npz":
        from simstairs.dataset.format import ShardError

        try:  # a folder is checked whole against its dataset.yaml and manifest
            ds = SimDataset(p, allow_partial=src.allow_partial)
        except ShardError as e:
            raise ValueError(f"data.sources[{i}]: {e}") from e
        for s in ds:
            c = s.cloud
            out.append(Cloud(c.points, c.label, c.cls, c.normals, c.up_cam.astype(np.float32), i))
            if src.max_samples and len(out) >= src.max_samples:
                break
        return out
    files = sorted(p.glob("*.txt")) + sorted(p.glob("*.ply")) if p.is_dir() else [p]
    if not files:
        raise ValueError(f"data.sources: {src.path!r} holds no shards, .txt or .ply files")
    for f in files[: src.max_samples or None]:
        ic = read_cloud(f)
        if ic.labels is None:
            raise ValueError(f"data.sources: {f} has no per-point labels (needed for training)")
        pts = ic.points.astype(np.float32)
        nrm = ic.normals.astype(np.float32) if ic.normals is not None else estimate_normals(pts)
        up = ic.up if ic.up is not None else np.array([0.0, -1.0, 0.0])
        out.append(Cloud(pts, ic.labels.astype(np.int16), None, nrm, up.astype(np.float32), i))
    return out


def _step_counts(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(steps (N,) int64: the paper labels with unlabelled (< 0) as 0, counts: points per
    step number, index 0 the non-step and unlabelled points)."""
    steps = np.where(labels > 0, labels, 0).astype(np.int64)
    return steps, np.bincount(steps, minlength=1)


def drop_sparse_treads(labels: np.ndarray, min_points: int) -> np.ndarray:
    """Paper labels (N,) with every step k of fewer than `min_points` points set to 0."""
    lab = np.asarray(labels)
    steps, counts = _step_counts(lab)
    sparse = counts < min_points
    sparse[0] = False
    return np.where(sparse[steps], 0, lab).astype(lab.dtype)


def class_tread_labels(labels: np.ndarray, cls: np.ndarray) -> np.ndarray:
    """Paper labels (N,) with the tread-class points (`cls` == 2) of step 0 (the robot's own
    tread, those behind it) numbered one past the largest step."""
    lab = np.asarray(labels)
    extra = (np.asarray(cls) == 2) & (lab == 0)
    return np.where(extra, int(lab.max(initial=0)) + 1, lab).astype(lab.dtype)


def load_data(cfg: DataConfig, seed: int) -> tuple[list[list[Cloud]], list[list[Cloud]]]:
    """(train, val) clouds per source; the split is fixed by `seed`."""
    if not cfg.sources:
        raise ValueError("data.sources is empty")
    check_int(cfg.min_tread_points, "data.min_tread_points", ge=0)
    if cfg.tread_labels not in TREAD_LABELS:
        raise ValueError(f"data.tread_labels must be one of {TREAD_LABELS}, got "
                         f"{cfg.tread_labels!r}")
    check_number(cfg.val_fraction, "data.val_fraction", ge=0, lt=1)
    train, val = [], []
    for i, src in enumerate(cfg.sources):
        check_number(src.weight, f"data.sources[{i}].weight", ge=0)
        clouds = _load_source(i, src)
        if cfg.min_tread_points > 0:
            clouds = [replace(c, labels=drop_sparse_treads(c.labels, cfg.min_tread_points))
                      for c in clouds]
        perm = np.random.default_rng([seed, 7, i]).permutation(len(clouds))
        n_val = int(round(cfg.val_fraction * len(clouds)))
        val.append([clouds[j] for j in perm[:n_val]])
        tr = [clouds[j] for j in perm[n_val:]]
        if cfg.tread_labels == "class":
            # training labels only: validation scores the net with the ordering, as eval
            # does, against the paper labels (the robot's own tread 0)
            tr = [c if c.cls is None else replace(c, labels=class_tread_labels(c.labels, c.cls))
                  for c in tr]
        train.append(tr)
    if not any(train):
        raise ValueError("data.sources: no training clouds")
    return train, val


def _as_sample(c: Cloud) -> PointSample:
    return PointSample(points=c.points, labels=c.labels, cls=c.cls, normals=c.normals, up=c.up)


def _resample(s: PointSample, n: int, rng: np.random.Generator, sampling: str = "random"
              ) -> PointSample:
    """`n` points of a sample, chosen as inference chooses them (see PointNet2Config.sampling)."""
    m = len(s.points)
    # the net's selection, then (a cloud smaller than n) padded with random repeats
    sel = select_input(s.points, n, sampling, rng) if m > n else rng.choice(m, n, replace=True)
    return PointSample(points=s.points[sel], labels=s.labels[sel],
                       cls=None if s.cls is None else s.cls[sel],
                       normals=None if s.normals is None else s.normals[sel], up=s.up)


def make_batch(samples: list[PointSample], mcfg: PointNet2Config, device):
    """Tensors for a batch: xyz (B,N,3), labels (B,N) long (clipped to K), normals (B,N,3),
    feats or None, BatchIndices. With mcfg.align_up each cloud is rotated to gravity-up."""
    rots = [up_alignment(s.up) if mcfg.align_up else np.eye(3) for s in samples]
    xyz = np.stack([s.points @ R.T for s, R in zip(samples, rots)]).astype(np.float32)
    lab = np.stack([np.minimum(s.labels, mcfg.num_steps) for s in samples]).astype(np.int64)
    nrm = np.stack([(s.normals if s.normals is not None else estimate_normals(s.points)) @ R.T
                    for s, R in zip(samples, rots)]).astype(np.float32)
    idx = collate_indices([compute_indices(x, mcfg) for x in xyz]).to(device)
    t = lambda a: torch.from_numpy(np.ascontiguousarray(a)).to(device)  # noqa: E731
    feats = None
    if mcfg.use_normals:
        # the net's normal features are estimated from the (noisy, resampled) points, as at
        # inference (predict_labels); the exact normals only drive the CSCE loss
        feats = t(np.stack([estimate_normals(x) for x in xyz]))
    return t(xyz), t(lab), t(nrm), feats, idx


def small_tread_weights(labels: np.ndarray, boost: float, ref_points: int) -> np.ndarray:
    """(B, N) float32 per-point CE weights from paper labels (B, N) (0 non-step, k >= 1 step,
    < 0 unlabelled): a point of step k whose cloud holds n_k < ref_points points of k weighs
    min(boost, sqrt(ref_points / n_k)); every other point 1 (see OptimConfig)."""
    _check_small_tread(boost, ref_points)
    w = np.ones(labels.shape, dtype=np.float32)
    if boost == 1.0:
        return w
    for b, lab in enumerate(labels):
        steps, n = _step_counts(lab)
        per_step = np.clip(np.sqrt(ref_points / np.maximum(n, 1.0)), 1.0, boost)
        per_step[0] = 1.0
        w[b] = per_step[steps]
    return w


def _check_small_tread(boost: float, ref_points: int) -> None:
    if boost < 1.0 or ref_points < 1:
        raise ValueError(f"train.small_tread_boost must be >= 1 and small_tread_points >= 1, "
                         f"got {boost!r} and {ref_points!r}")


def class_weights(train_sets: list[list[Cloud]], num_steps: int, mode: str) -> np.ndarray | None:
    """(K+1,) CE weights from the label histogram of the training clouds (see OptimConfig)."""
    if mode == "none":
        return None
    if mode != "sqrt_inverse":
        raise ValueError(f"train.class_weighting must be 'sqrt_inverse' or 'none', got {mode!r}")
    hist = np.zeros(num_steps + 1)
    for src in train_sets:
        for c in src:
            hist += np.bincount(np.minimum(c.labels, num_steps), minlength=num_steps + 1)
    w = np.ones(num_steps + 1)
    present = hist > 0
    w[present] = np.sqrt(hist.max() / hist[present])
    return np.clip(w, 1.0, 10.0)


def _lr_at(step: float, total: float, warm: float, base: float) -> float:
    if step < warm:
        return base * (step + 1) / max(1.0, warm)
    p = (step - warm) / max(1.0, total - warm)
    return base * 0.5 * (1 + math.cos(math.pi * min(1.0, p)))


def evaluate_val(model: PointNet2Seg, val: list[Cloud], mcfg: PointNet2Config, device,
                 seed: int, full: bool = True) -> dict[str, Any]:
    """Point accuracy and label mIoU on the val clouds; with `full`, also the modeling
    metrics (HE, DE, FP, FN) from the predicted labels vs the oracle labels' model."""
    from simstairs.modeling import model_stairs
    from simstairs.nn.pointnet2 import predict_labels

    if not val:
        return {}
    inter = np.zeros(mcfg.num_steps + 1)
    union = np.zeros(mcfg.num_steps + 1)
    correct = total = tread_inter = tread_union = 0
    he, de, cnt_ok = [], [], 0
    for i, c in enumerate(val):
        R = up_alignment(c.up) if mcfg.align_up else np.eye(3)
        pred = predict_labels(model, c.points @ R.T, mcfg, device,
                              np.random.default_rng([seed, i]),
                              up=None if mcfg.align_up else c.up)
        true = np.minimum(c.labels, mcfg.num_steps)
        tread_inter += int(((pred > 0) & (true > 0)).sum())
        tread_union += int(((pred > 0) | (true > 0)).sum())
        correct += int((pred == true).sum())
        total += len(true)
        for k in range(mcfg.num_steps + 1):
            a, b = pred == k, true == k
            inter[k] += (a & b).sum()
            union[k] += (a | b).sum()
        if full:
            mp = model_stairs(c.points, pred)
            mt = model_stairs(c.points, true)
            cnt_ok += int(mp.num_treads == mt.num_treads)
            if mp.step_height_m is not None and mt.step_height_m is not None:
                he.append(abs(mp.step_height_m - mt.step_height_m))
                de.append(abs(mp.step_depth_m - mt.step_depth_m))
    present = union > 0
    out = {"val_acc": correct / max(1, total),
           "val_miou": float((inter[present] / union[present]).mean()),
           # tread vs not, whatever the order: what grouping and plane fitting need first
           "val_tread_iou": tread_inter / max(1, tread_union)}
    if full:
        out.update({"val_count_ok": cnt_ok / len(val),
                    "val_HE_m": float(np.mean(he)) if he else None,
                    "val_DE_m": float(np.mean(de)) if de else None})
    return out


LOG_FIELDS = ("epoch", "lr", "train_loss", "train_ce", "train_cs", "train_acc", "val_acc",
              "val_miou", "val_tread_iou", "val_count_ok", "val_HE_m", "val_DE_m",
              "samples_per_s", "epoch_s")


def _plot_curves(log_path: Path, png: Path) -> None:
    from simstairs.viz import _figure, save_figure

    with open(log_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    ep = [int(r["epoch"]) for r in rows]
    g = lambda k: [float(r[k]) if r[k] not in ("", "None") else np.nan for r in rows]  # noqa: E731
    fig, (a0, a1, a2) = _figure(3, width=5, height=3.6)
    a0.plot(ep, g("train_loss"), label="loss")
    a0.plot(ep, g("train_ce"), label="CE")
    a0.plot(ep, g("train_cs"), label="L_cs")
    a0.set_title("training loss")
    a0.legend()
    a1.plot(ep, g("train_acc"), label="train acc")
    a1.plot(ep, g("val_acc"), label="val acc")
    a1.plot(ep, g("val_miou"), label="val mIoU")
    a1.plot(ep, g("val_tread_iou"), label="val tread IoU")
    a1.set_title("labels")
    a1.legend()
    for key, name in (("val_HE_m", "HE mm"), ("val_DE_m", "DE mm")):
        pts = [(e, 1000 * v) for e, v in zip(ep, g(key)) if np.isfinite(v)]  # every val_every
        if pts:
            a2.plot(*zip(*pts), "o-", label=name)
    a2.set_title("val modeling error vs oracle")
    if a2.lines:
        a2.legend()
    for a in (a0, a1, a2):
        a.set_xlabel("epoch")
    save_figure(fig, png)


def _init_weights(model: PointNet2Seg, path: str, device) -> None:
    """Load the weights of checkpoint `path` into `model`; ValueError naming `init` when a
    layer is missing or has another shape (another width, num_steps or use_normals)."""
    src, _, _ = load_checkpoint(path, device)
    want, have = model.state_dict(), src.state_dict()
    bad = sorted({k for k in want.keys() | have.keys()
                  if k not in want or k not in have or have[k].shape != want[k].shape})
    if bad:
        raise ValueError(f"init={path!r}: its layers do not match model=... (first differing: "
                         f"{bad[0]})")
    model.load_state_dict(have)


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Run (or resume) a training; returns the final metrics and paths."""
    from tqdm import tqdm

    if cfg.train.loss not in ("ce", "csce"):
        raise ValueError(f"train.loss must be 'ce' or 'csce', got {cfg.train.loss!r}")
    _check_small_tread(cfg.train.small_tread_boost, cfg.train.small_tread_points)
    check_number(cfg.train.focal_gamma, "train.focal_gamma", ge=0)
    if cfg.data.tread_labels == "class" and cfg.model.order != "height":
        # a net that learns the order would be taught the robot's own tread as a step
        raise ValueError("data.tread_labels=class needs model.order=height, got "
                         f"model.order={cfg.model.order!r}")
    torch.set_num_threads(max(1, cfg.train.threads))
    device = resolve_device(cfg.train.device)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    augment = build_augmentations(cfg.augment)
    train_sets, val_sets = load_data(cfg.data, cfg.seed)
    val = [c for v in val_sets for c in v]
    weights = np.array([s.weight if len(t) else 0.0 for s, t in zip(cfg.data.sources, train_sets)])
    if weights.sum() <= 0:
        raise ValueError("data.sources: every source with training clouds has weight 0")
    weights = weights / weights.sum()
    cw = class_weights(train_sets, cfg.model.num_steps, cfg.train.class_weighting)
    cw_t = None if cw is None else torch.as_tensor(cw, dtype=torch.float32, device=device)
    torch.manual_seed(cfg.seed)
    model = PointNet2Seg(cfg.model).to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.train.lr, weight_decay=cfg.train.weight_decay)
    resolved = _resolved(cfg)
    start, best = 0, -1.0
    last = out / "last.pt"
    log_path = out / "log.csv"
    if cfg.resume and last.is_file():
        m, mcfg, extra = load_checkpoint(last, device)
        if asdict(mcfg) != asdict(cfg.model):
            raise ValueError(f"{last}: its model config differs from model=...; use another out=")
        model.load_state_dict(m.state_dict())
        if "optimizer" in extra:
            opt.load_state_dict(extra["optimizer"])
        start, best = int(extra["epoch"]), float(extra.get("best_val_miou", -1.0))
    else:
        if log_path.exists():
            log_path.unlink()
        if cfg.init:
            _init_weights(model, cfg.init, device)
    bs = cfg.train.batch_size
    steps_per_epoch = max(1, cfg.data.samples_per_epoch // bs)
    total = cfg.train.epochs * steps_per_epoch
    warm = cfg.train.warmup_epochs * steps_per_epoch
    metrics: dict[str, Any] = {}
    for epoch in range(start, cfg.train.epochs):
        rng = np.random.default_rng([cfg.seed, 1, epoch])
        model.train()
        t0 = time.perf_counter()
        sums = {"loss": 0.0, "ce": 0.0, "cs": 0.0}
        correct = seen = 0
        bar = tqdm(range(steps_per_epoch), desc=f"epoch {epoch + 1}/{cfg.train.epochs}",
                   disable=not cfg.progress, leave=False)
        for step in bar:
            batch = []
            for _ in range(bs):
                src = int(rng.choice(len(weights), p=weights))
                c = train_sets[src][int(rng.integers(len(train_sets[src])))]
                s = augment(_as_sample(c), rng)
                if len(s.points) < 16:  # an augmentation removed nearly everything
                    s = _as_sample(c)
                batch.append(_resample(s, cfg.model.input_points, rng, cfg.model.sampling))
            xyz, lab, nrm, feats, idx = make_batch(batch, cfg.model, device)
            pw = None
            if cfg.train.small_tread_boost != 1.0:
                # from the paper labels before make_batch clips them to num_steps (tread: 1)
                pw = torch.from_numpy(small_tread_weights(
                    np.stack([s.labels for s in batch]), cfg.train.small_tread_boost,
                    cfg.train.small_tread_points)).to(device)
            for g in opt.param_groups:
                g["lr"] = _lr_at(epoch * steps_per_epoch + step, total, warm, cfg.train.lr)
            logits = model(xyz, idx, feats)
            switch = cfg.train.csce_switch_epoch if cfg.train.loss == "csce" else 10**9
            loss, parts = csce_loss(logits, lab, nrm, epoch, switch, cfg.train.csce_lambda,
                                    class_weight=cw_t, point_weight=pw,
                                    focal_gamma=cfg.train.focal_gamma)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sums["loss"] += loss.item()
            sums["ce"] += float(parts["ce"])
            sums["cs"] += float(parts["cs"])
            correct += int((logits.argmax(-1) == lab).sum())
            seen += lab.numel()
            bar.set_postfix(loss=f"{loss.item():.3f}")
        epoch_s = time.perf_counter() - t0
        full = cfg.train.val_every > 0 and (epoch + 1) % cfg.train.val_every == 0 \
            or epoch + 1 == cfg.train.epochs
        vm = evaluate_val(model, val, cfg.model, device, cfg.seed, full=full)
        row = {"epoch": epoch + 1, "lr": opt.param_groups[0]["lr"],
               "train_loss": sums["loss"] / steps_per_epoch, "train_ce": sums["ce"] / steps_per_epoch,
               "train_cs": sums["cs"] / steps_per_epoch, "train_acc": correct / max(1, seen),
               "samples_per_s": steps_per_epoch * bs / epoch_s, "epoch_s": epoch_s, **vm}
        new_file = not log_path.exists()
        with open(log_path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=LOG_FIELDS, extrasaction="ignore")
            if new_file:
                w.writeheader()
            w.writerow({k: row.get(k, "") for k in LOG_FIELDS})
        score = vm.get("val_miou", row["train_acc"])
        extra = {"epoch": epoch + 1, "config": resolved, "metrics": row,
                 "best_val_miou": max(best, score), "optimizer": opt.state_dict()}
        if score > best:
            best = score
            save_checkpoint(out / "best.pt", model, cfg.model, {k: v for k, v in extra.items()
                                                                  if k != "optimizer"})
        save_checkpoint(last, model, cfg.model, extra)
        _plot_curves(log_path, out / "curves.png")
        metrics = row
        if cfg.progress:
            print(f"epoch {epoch + 1}: loss {row['train_loss']:.4f} acc {row['train_acc']:.3f} "
                  f"val mIoU {vm.get('val_miou', float('nan')):.3f} "
                  f"({row['samples_per_s']:.1f} samples/s)", flush=True)
    return {"out": str(out), "best": str(out / "best.pt"), "last": str(last), "metrics": metrics}


def _resolved(cfg: TrainConfig) -> dict[str, Any]:
    from omegaconf import OmegaConf

    from simstairs.versions import package_versions

    return {"config": OmegaConf.to_container(OmegaConf.structured(cfg)),
            "versions": package_versions(), "pid": os.getpid()}
