"""PointNet++ (single-scale grouping) per-point segmentation of stair treads (paper III.B).

The net predicts for every point one of K+1 classes: 0 non-step, 1..K the step order (the
paper's labels; 1 = the first step the robot would step onto).

Layout (measured fastest on CPU: benchmarks/nn_ops.py): features are channel-last rows (B * points, C) through `Linear` +
`BatchNorm1d`, and all sampling/grouping indices are computed outside autograd by numba
(`simstairs.nn.ops.compute_indices`, cacheable per cloud) and passed in as `BatchIndices`.

Architecture (`width="ssg"`; `"lite"` halves every channel count):
  input features f0 = [xyz (+ normals)]                            (N, 3 | 6)
  SA_l, l = 1..4: FPS npoints[l-1] centroids, ball query radii[l-1] x nsample,
     MLP [32,32,64] [64,64,128] [128,128,256] [256,256,512] on [(x_j - c)/r, f_j], max-pool
  FP_l, l = 4..1: 3-NN inverse-distance interpolation + skip features,
     MLP [256,256] [256,256] [256,128] [128,128,128]
  head: Linear 128 + BN + ReLU (+ dropout) + Linear K+1 -> logits
Relative group coordinates are divided by the level's radius (unit-scale inputs to every
level). The first Linear of each SA/FP MLP is evaluated before gathering (on the source
points, then gathered/interpolated), which is the same function as applying it to each
grouped row, at a fraction of the cost.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from simstairs.nn.ops import BatchIndices, CloudIndices, collate_indices, compute_indices, \
    normals_and_tree_beside, range_select, voxel_select
from simstairs.validation import check_int, check_number, count_at_least_one

__all__ = [
    "PointNet2Config", "PointNet2Seg", "CheckpointError", "tread_model", "validate_config",
    "prepare_inference", "select_input", "predict_labels", "save_checkpoint", "load_checkpoint",
    "fuse_for_inference",
    "resolve_device",
]

_SA_SSG = ((32, 32, 64), (64, 64, 128), (128, 128, 256), (256, 256, 512))
_FP_SSG = ((256, 256), (256, 256), (256, 128), (128, 128, 128))
_HEAD_SSG = 128


@dataclass
class PointNet2Config:
    """PointNet++ segmentation net (structured-config schema; `model:` group).

    Every net trained with one config must be fed clouds indexed with the same config
    (`compute_indices(xyz, cfg)`); checkpoints store it.
    """

    #: K, the largest step index predicted; the net has K+1 classes (0 non-step, 1..K order)
    num_steps: int = 16
    #: channel widths: "ssg" the standard PointNet++ SSG channels (~0.96M parameters),
    #: "lite" half of every channel count (~0.24M parameters, ~3x faster on CPU)
    width: str = "ssg"
    #: centroids sampled (FPS) at each set-abstraction level; len = number of levels;
    #: npoints[0] <= input_points, non-increasing
    npoints: list[int] = field(default_factory=lambda: [1024, 256, 64, 16])
    #: ball-query radius of each level, metres (len = len(npoints))
    radii: list[float] = field(default_factory=lambda: [0.1, 0.2, 0.4, 0.8])
    #: neighbours grouped per centroid (ball query, padded with the first neighbour)
    nsample: int = 32
    #: also feed per-point unit normals (estimated, or exact in simulation) as features
    use_normals: bool = False
    #: dropout before the last head layer (0 = off; dropout's mask RNG is slow on CPU)
    dropout: float = 0.0
    #: points the net sees per cloud (training and inference select them by `sampling`;
    #: smaller clouds are padded with repeats)
    input_points: int = 4096
    #: rotate each cloud so its gravity-up is the optical frame's up (0, -1, 0) before the
    #: net sees it (train: the sample's up; inference: the caller's up, e.g. an IMU). Step
    #: order is "higher/lower than the robot": with gravity aligned the net need not infer it.
    align_up: bool = True
    #: how a cloud is reduced to input_points, the same in training and inference so the
    #: net sees the neighbourhood densities it was trained on: "random" (uniform over the
    #: sensor's points, ~0.1 ms), "range" (weights range^2: far treads keep more points,
    #: ~0.3 ms) or "voxel" (spatially even, ~5 ms)
    sampling: str = "random"
    #: where the step order comes from: "net" (the argmax label is the order, the paper's
    #: labelling) or "height" (any label >= 1 means tread; `order_by_height` numbers the
    #: treads from their heights and the view direction). With "height", num_steps = 1
    #: (tread vs non-step) is a natural choice: the net learns a local property only.
    order: str = "net"


def tread_model() -> PointNet2Config:
    """The shipped recipe (conf/model/tread.yaml): lite, num_steps 1 (tread vs non-step),
    estimated normals as features, range^2 input sampling, step order from heights
    (`order="height"`)."""
    return PointNet2Config(num_steps=1, width="lite", use_normals=True, sampling="range",
                           order="height")


SAMPLINGS = ("random", "range", "voxel")


def select_input(points: np.ndarray, target: int, sampling: str,
                 rng: np.random.Generator) -> np.ndarray:
    """(<= target,) sorted int64 indices of the net's input points of a cloud (N, 3) by
    `sampling` (PointNet2Config.sampling); all of them when N <= target."""
    n = points.shape[0]
    if n <= target:
        return np.arange(n, dtype=np.int64)
    if sampling == "voxel":
        return voxel_select(points, target, rng)
    if sampling == "range":
        return range_select(points, target, rng)
    return np.sort(rng.choice(n, target, replace=False))


def validate_config(cfg: PointNet2Config) -> None:
    """Raise ValueError naming the first inconsistent field of `cfg`."""
    if cfg.sampling not in SAMPLINGS:
        raise ValueError(f"model.sampling must be one of {SAMPLINGS}, got {cfg.sampling!r}")
    if cfg.order not in ("net", "height"):
        raise ValueError(f"model.order must be 'net' or 'height', got {cfg.order!r}")
    check_int(cfg.num_steps, "model.num_steps")
    if cfg.width not in ("ssg", "lite"):
        raise ValueError(f"model.width must be 'ssg' or 'lite', got {cfg.width!r}")
    npts, radii = list(cfg.npoints), list(cfg.radii)
    if not npts or len(npts) != len(radii):
        raise ValueError(f"model.npoints {npts} and model.radii {radii} must be non-empty and "
                         "of equal length")
    if len(npts) > len(_SA_SSG):
        raise ValueError(f"model.npoints: at most {len(_SA_SSG)} levels, got {len(npts)}")
    if any(int(b) > int(a) for a, b in zip(npts, npts[1:])) or min(npts) < 1:
        raise ValueError(f"model.npoints must be positive and non-increasing, got {npts}")
    if npts[0] > cfg.input_points:
        raise ValueError(f"model.npoints[0] = {npts[0]} exceeds model.input_points = "
                         f"{cfg.input_points}")
    if min(radii) <= 0:
        raise ValueError(f"model.radii must be > 0, got {radii}")
    check_int(cfg.nsample, "model.nsample")
    check_number(cfg.dropout, "model.dropout", ge=0, lt=1)


def _width(c: int, width: str) -> int:
    return c if width == "ssg" else max(1, c // 2)


class _Rows(nn.Module):
    """Linear(no bias) + BatchNorm1d + ReLU layers on (rows, C) tensors."""

    def __init__(self, cin: int, chans: tuple[int, ...]):
        super().__init__()
        layers: list[nn.Module] = []
        for c in chans:
            layers += [nn.Linear(cin, c, bias=False), nn.BatchNorm1d(c), nn.ReLU(inplace=True)]
            cin = c
        self.net = nn.Sequential(*layers)
        self.out_channels = cin

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class _SetAbstraction(nn.Module):
    def __init__(self, cin_feat: int, chans: tuple[int, ...], radius: float):
        super().__init__()
        self.radius = float(radius)
        self.lin0 = nn.Linear(3 + cin_feat, chans[0], bias=False)
        self.bn0 = nn.BatchNorm1d(chans[0])
        self.rest = _Rows(chans[0], chans[1:])
        self.out_channels = chans[-1]

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor, fps: torch.Tensor,
                group: torch.Tensor, nsample: int) -> tuple[torch.Tensor, torch.Tensor]:
        # xyz (R, 3), feats (R, C) rows of the previous level; returns (R', 3), (R', C')
        inv_r = 1.0 / self.radius
        new_xyz = xyz.index_select(0, fps)
        # W [(x_j - c)/r, f_j] = W [x_j/r, f_j] - W_xyz c/r : first layer before gathering
        h = self.lin0(torch.cat([xyz * inv_r, feats], dim=1))
        hc = F.linear(new_xyz * inv_r, self.lin0.weight[:, :3])
        c0 = h.shape[1]
        g = h.index_select(0, group).view(-1, nsample, c0) - hc.unsqueeze(1)
        g = F.relu(self.bn0(g.view(-1, c0)), inplace=True)
        g = self.rest(g)
        g = g.view(-1, nsample, g.shape[1])
        # inference: amax (no argmax indices, ~30 % of the net's time); training: max, whose
        # backward sends a padded group's gradient to one copy where amax's splits it (the
        # same sum, other float rounding: training stays bit-identical to earlier commits)
        out = g.amax(dim=1) if not torch.is_grad_enabled() else g.max(dim=1).values
        return new_xyz, out


class _FeaturePropagation(nn.Module):
    def __init__(self, c_coarse: int, c_skip: int, chans: tuple[int, ...]):
        super().__init__()
        self.lin_coarse = nn.Linear(c_coarse, chans[0], bias=False)
        self.lin_skip = nn.Linear(c_skip, chans[0], bias=False) if c_skip > 0 else None
        self.bn0 = nn.BatchNorm1d(chans[0])
        self.rest = _Rows(chans[0], chans[1:])
        self.out_channels = chans[-1]

    def forward(self, coarse: torch.Tensor, skip: torch.Tensor | None, idx: torch.Tensor,
                w: torch.Tensor) -> torch.Tensor:
        # coarse (Rc, Cc); skip (Rf, Cf); idx (Rf * 3,) flat; w (B, Mf, 3)
        hc = self.lin_coarse(coarse)  # linear commutes with the interpolation
        c0 = hc.shape[1]
        h = (hc.index_select(0, idx).view(-1, 3, c0) * w.reshape(-1, 3, 1)).sum(dim=1)
        if self.lin_skip is not None and skip is not None:
            h = h + self.lin_skip(skip)
        h = F.relu(self.bn0(h), inplace=True)
        return self.rest(h)


class PointNet2Seg(nn.Module):
    """PointNet++ SSG segmentation net; see the module docstring for the architecture.

    forward(xyz (B, N, 3) float32 metres, idx: BatchIndices of those clouds (computed with
    this net's config), feats (B, N, 3) unit normals when cfg.use_normals else None)
    -> logits (B, N, K+1) float32.
    """

    def __init__(self, cfg: PointNet2Config):
        super().__init__()
        validate_config(cfg)
        self.cfg = cfg
        wd = cfg.width
        cin = 3 + (3 if cfg.use_normals else 0)  # level-0 features: xyz (+ normals)
        self.in_channels = cin
        levels = len(cfg.npoints)
        self.sa = nn.ModuleList()
        chans = [cin]
        for l in range(levels):
            mlp = tuple(_width(c, wd) for c in _SA_SSG[l])
            self.sa.append(_SetAbstraction(chans[-1], mlp, cfg.radii[l]))
            chans.append(mlp[-1])
        # FP modules from the deepest level up; _FP_SSG[-levels:] keeps the last (finest) ones
        self.fp = nn.ModuleList()
        c_coarse = chans[-1]
        fp_specs = _FP_SSG[len(_FP_SSG) - levels:]
        for j, l in enumerate(range(levels, 0, -1)):
            mlp = tuple(_width(c, wd) for c in fp_specs[j])
            self.fp.append(_FeaturePropagation(c_coarse, chans[l - 1], mlp))
            c_coarse = mlp[-1]
        hid = _width(_HEAD_SSG, wd)
        head: list[nn.Module] = [nn.Linear(c_coarse, hid, bias=False), nn.BatchNorm1d(hid),
                                 nn.ReLU(inplace=True)]
        if cfg.dropout > 0:
            head.append(nn.Dropout(cfg.dropout))
        head.append(nn.Linear(hid, cfg.num_steps + 1))
        self.head = nn.Sequential(*head)

    @property
    def num_classes(self) -> int:
        return self.cfg.num_steps + 1

    def forward(self, xyz: torch.Tensor, idx: BatchIndices,
                feats: torch.Tensor | None = None) -> torch.Tensor:
        if xyz.dim() != 3 or xyz.shape[-1] != 3:
            raise ValueError(f"xyz must have shape (B, N, 3), got {tuple(xyz.shape)}")
        b, n, _ = xyz.shape
        levels = len(self.sa)
        if idx.batch != b or idx.sizes[0] != n or len(idx.fps) != levels \
                or idx.nsample != self.cfg.nsample:
            raise ValueError(f"indices (batch {idx.batch}, sizes {idx.sizes}, nsample "
                             f"{idx.nsample}) do not match xyz {tuple(xyz.shape)} and the config "
                             f"(levels {levels}, nsample {self.cfg.nsample})")
        if self.cfg.use_normals:
            if feats is None or tuple(feats.shape) != (b, n, 3):
                raise ValueError("this net uses normals: pass feats (B, N, 3), got "
                                 f"{None if feats is None else tuple(feats.shape)}")
            f0 = torch.cat([xyz, feats.to(xyz.dtype)], dim=-1)
        else:
            if feats is not None:
                raise ValueError("this net was configured without normals (use_normals=False) "
                                 "but feats were passed")
            f0 = xyz
        xyz_rows = xyz.reshape(b * n, 3)
        pos = [xyz_rows]
        fs = [f0.reshape(b * n, self.in_channels)]
        for l, sa in enumerate(self.sa):
            p, f = sa(pos[-1], fs[-1], idx.fps[l], idx.group[l], idx.nsample)
            pos.append(p)
            fs.append(f)
        h = fs[-1]
        for j, fp in enumerate(self.fp):
            l = levels - 1 - j  # propagate level l+1 -> level l
            h = fp(h, fs[l], idx.interp_idx[l], idx.interp_w[l])
        return self.head(h).view(b, n, self.num_classes)


# --------------------------------------------------------------------------- inference


def up_alignment(up) -> np.ndarray:
    """(3, 3) rotation R with R @ up = (0, -1, 0) (the smallest such rotation); identity for
    up None."""
    target = np.array([0.0, -1.0, 0.0])
    if up is None:
        return np.eye(3)
    u = np.asarray(up, dtype=np.float64)
    u = u / np.linalg.norm(u)
    v = np.cross(u, target)
    c = float(u @ target)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _bn_scale_shift(bn: nn.BatchNorm1d) -> tuple[torch.Tensor, torch.Tensor]:
    """(a, b) with bn(x) = a * x + b in eval mode (running statistics)."""
    a = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    return a, bn.bias - bn.running_mean * a


def _folded_linear(lin: nn.Linear, a: torch.Tensor, b: torch.Tensor | None) -> nn.Linear:
    """Linear x -> a * lin(x) + b (b None: no bias added; lin's own bias scaled by a)."""
    out = nn.Linear(lin.in_features, lin.out_features, bias=b is not None or lin.bias is not None,
                    device=lin.weight.device, dtype=lin.weight.dtype)
    with torch.no_grad():
        out.weight.copy_(lin.weight * a[:, None])
        if out.bias is not None:
            bias = torch.zeros_like(a) if lin.bias is None else lin.bias * a
            out.bias.copy_(bias + (0 if b is None else b))
    return out


def _fold_rows(layers: nn.Sequential) -> nn.Sequential:
    """Linear + BatchNorm1d pairs of a Sequential folded into one Linear each."""
    mods = list(layers)
    out: list[nn.Module] = []
    i = 0
    while i < len(mods):
        if isinstance(mods[i], nn.Linear) and i + 1 < len(mods) \
                and isinstance(mods[i + 1], nn.BatchNorm1d):
            out.append(_folded_linear(mods[i], *_bn_scale_shift(mods[i + 1])))
            i += 2
        else:
            out.append(mods[i])
            i += 1
    return nn.Sequential(*out)


def fuse_for_inference(model: PointNet2Seg) -> PointNet2Seg:
    """An inference-only copy of `model` (eval mode) with every BatchNorm1d folded into the
    Linear before it: the same logits up to float rounding (tests: 1e-4), ~20 % less time
    per forward on 2 CPU cores (benchmarks/inference.py). Folding is exact because every BN
    follows a linear map: in a set abstraction the BN acts on W x_j - W_xyz c, so the scale
    goes into W (both terms) and the shift into the bias added before the gather; in a
    feature propagation it acts on an interpolation (weights summing to 1) of W_c x plus
    W_s skip, so the scale goes into both and the shift into W_c's bias. The copy has no
    running statistics to train: `save_checkpoint` refuses it."""
    import copy

    m = copy.deepcopy(model).eval()
    with torch.no_grad():
        for sa in m.sa:
            a, b = _bn_scale_shift(sa.bn0)
            sa.lin0 = _folded_linear(sa.lin0, a, b)  # hc uses lin0.weight[:, :3], no bias
            sa.bn0 = nn.Identity()
            sa.rest.net = _fold_rows(sa.rest.net)
        for fp in m.fp:
            a, b = _bn_scale_shift(fp.bn0)
            fp.lin_coarse = _folded_linear(fp.lin_coarse, a, b)  # interpolated: b passes
            if fp.lin_skip is not None:
                fp.lin_skip = _folded_linear(fp.lin_skip, a, None)
            fp.bn0 = nn.Identity()
            fp.rest.net = _fold_rows(fp.rest.net)
        m.head = _fold_rows(m.head)
    m.fused = True
    return m


def _input_indices(pts: np.ndarray, cfg: PointNet2Config, rng: np.random.Generator) -> np.ndarray:
    """prepare_inference's sel (checked float32 points (N, 3), N >= 1)."""
    target = cfg.input_points
    sel = select_input(pts, target, cfg.sampling, rng)
    if sel.shape[0] < target:
        sel = np.concatenate([sel, rng.choice(sel, target - sel.shape[0], replace=True)])
    return sel


def _checked_points(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    return pts


def prepare_inference(points: np.ndarray, cfg: PointNet2Config,
                      rng: np.random.Generator) -> tuple[np.ndarray, CloudIndices]:
    """Pick the net's `cfg.input_points` points of a raw cloud (N, 3) by `cfg.sampling`
    (`select_input`), or — for smaller clouds — all points padded with random repeats
    (duplicates are harmless to max-pooling). Returns sel (input_points,) int64 indices
    into `points` and the CloudIndices of points[sel]."""
    pts = _checked_points(points)
    if pts.shape[0] == 0:
        raise ValueError("prepare_inference: empty cloud")
    sel = _input_indices(pts, cfg, rng)
    return sel, compute_indices(pts[sel], cfg)


def _to_all_points(values: np.ndarray, sel: np.ndarray, tree, pts: np.ndarray,
                   input_points: int) -> np.ndarray:
    """Per-point values (N, ...) from per-selected-point values (len(sel), ...): a selected
    point keeps its own, every other point takes its nearest selected point's (tree: the
    KD-tree of pts[sel])."""
    out = np.empty((pts.shape[0],) + values.shape[1:], dtype=values.dtype)
    out[sel] = values
    if pts.shape[0] > input_points:
        rest = np.ones(pts.shape[0], dtype=bool)
        rest[sel] = False
        _, nn_idx = tree.query(pts[rest].astype(np.float64), k=1, workers=-1)
        out[rest] = values[nn_idx]
    return out


def predict_labels(model: PointNet2Seg, points: np.ndarray, cfg: PointNet2Config | None = None,
                   device: str | torch.device = "cpu", rng: np.random.Generator | None = None,
                   normals: np.ndarray | None = None, up: np.ndarray | None = None,
                   cam_height_m: float | None = None, passes: int = 1) -> np.ndarray:
    """(N,) int16 predicted labels (0 non-step, k step order) of every point of a raw cloud
    (N, 3) camera-frame metres: the net runs on `prepare_inference`'s points, the argmax
    labels go back to all N points by their nearest selected point (scipy cKDTree).
    With cfg.use_normals, `normals` (N, 3) are used, or estimated (kNN PCA) when None.
    With cfg.order = "height" the tread points are numbered by
    `simstairs.ordering.order_by_height` with `up` (gravity up in the points'
    frame; default (0, -1, 0), which is exact for align_up nets fed aligned points) and
    `cam_height_m` (the camera's height above the robot's stand surface, if known).
    cfg defaults to the model's; rng to default_rng(0) (a deterministic subset).
    passes > 1: the net runs on that many point subsets (drawn one after the other from
    rng), each point's class probabilities (softmax, sent to all points as above) are
    averaged, the label is their argmax: less dependence on which points one subset
    happened to hold, at one more forward pass each.

    The normals and the KD-tree of the selected points (which the label transfer reuses)
    are computed beside the net's indices (`ops.normals_and_tree_beside`, two threads; the
    same result as one after the other)."""
    cfg = cfg if cfg is not None else model.cfg
    rng = rng if rng is not None else np.random.default_rng(0)
    count_at_least_one(passes, "passes")
    pts = _checked_points(points)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int16)
    dev = resolve_device(device) if isinstance(device, str) else device
    was_training = model.training
    model.eval()
    prob = None
    try:
        for _ in range(passes):
            sel = _input_indices(pts, cfg, rng)
            xyz = np.ascontiguousarray(pts[sel])
            k = 16 if cfg.use_normals and normals is None else 0  # 0: the tree only
            ci, nrm_sel, tree = normals_and_tree_beside(xyz, lambda: compute_indices(xyz, cfg), k)
            feats = None
            if cfg.use_normals:
                nrm = nrm_sel if k else np.asarray(normals, np.float32)[sel]
                feats = torch.from_numpy(np.ascontiguousarray(nrm))[None].to(dev)
            with torch.inference_mode():
                logits = model(torch.from_numpy(xyz)[None].to(dev), collate_indices([ci]).to(dev),
                               feats)[0]
                if passes == 1:
                    lab_sel = logits.argmax(dim=-1).to(torch.int16).cpu().numpy()
                else:
                    p_sel = torch.softmax(logits, dim=-1).cpu().numpy()
            if passes == 1:
                out = _to_all_points(lab_sel, sel, tree, pts, cfg.input_points)
            else:
                p_all = _to_all_points(p_sel, sel, tree, pts, cfg.input_points)
                prob = p_all if prob is None else prob + p_all
    finally:
        model.train(was_training)
    if passes > 1:
        out = prob.argmax(axis=1).astype(np.int16)
    if cfg.order == "height":
        from simstairs.ordering import order_by_height

        out = order_by_height(pts, out > 0, up, cam_height_m=cam_height_m)
    return out


# --------------------------------------------------------------------------- checkpoints


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read or does not match its own config."""


_FORMAT = "simstairs.pointnet2"
_VERSION = 1


def _plain(x: Any, where: str) -> Any:
    """x as tensors and plain python types only (what torch.load(weights_only=True) reads)."""
    if isinstance(x, np.generic):  # before float: np.float64 subclasses float
        return x.item()
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    if isinstance(x, torch.Tensor):
        return x.detach().cpu()
    if isinstance(x, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(x))
    if isinstance(x, Path):
        return str(x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return _plain(dataclasses.asdict(x), where)
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if not isinstance(k, (str, int)):
                raise TypeError(f"checkpoint extra{where}: key {k!r} is not a str or int")
            out[k] = _plain(v, f"{where}[{k!r}]")
        return out
    if isinstance(x, (list, tuple)):
        vals = [_plain(v, f"{where}[{i}]") for i, v in enumerate(x)]
        return vals if isinstance(x, list) else tuple(vals)
    try:  # omegaconf containers
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(x, (DictConfig, ListConfig)):
            return _plain(OmegaConf.to_container(x, resolve=True), where)
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"checkpoint extra{where}: {type(x).__name__} is not a tensor or plain "
                    "python value")


def save_checkpoint(path: str | os.PathLike, model: PointNet2Seg, cfg: PointNet2Config,
                    extra: dict | None = None) -> Path:
    """Write {format, version, config (plain dict), state_dict, extra} to `path` with
    torch.save, atomically (a temporary file in the same folder, then renamed). `extra`
    (resolved training config, metrics, epoch, optimizer state ...) may hold tensors, numpy
    arrays/scalars (converted), dataclasses / OmegaConf containers (converted) and plain
    python values; anything else raises TypeError before writing."""
    if getattr(model, "fused", False):
        raise ValueError("save_checkpoint: this is a fuse_for_inference copy (no BatchNorm "
                         "statistics); save the model it was made from")
    path = Path(path)
    payload = {
        "format": _FORMAT,
        "version": _VERSION,
        "config": _plain(dataclasses.asdict(cfg), ".config"),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "extra": _plain(dict(extra or {}), ""),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            torch.save(payload, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def load_checkpoint(path: str | os.PathLike, device: str | torch.device = "cpu"
                    ) -> tuple[PointNet2Seg, PointNet2Config, dict]:
    """(model in eval mode on `device`, its config, extra) from a save_checkpoint file.
    Reads with torch.load(weights_only=True). A missing, corrupt or truncated file, a file
    of another format, or a state dict that does not match the stored config (missing or
    unexpected keys, shape mismatches) raises CheckpointError naming the file."""
    path = Path(path)
    dev = resolve_device(device) if isinstance(device, str) else device
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path}: file not found")
    try:
        data = torch.load(path, map_location=dev, weights_only=True)
    except Exception as e:  # pickle/zip errors for corrupt or truncated files
        raise CheckpointError(f"checkpoint {path}: cannot be read (corrupt or truncated?): "
                              f"{type(e).__name__}: {e}") from e
    if not isinstance(data, dict) or data.get("format") != _FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a {_FORMAT} checkpoint")
    if data.get("version") != _VERSION:
        raise CheckpointError(f"checkpoint {path}: version {data.get('version')!r}, this code "
                              f"reads version {_VERSION}")
    for key in ("config", "state_dict", "extra"):
        if not isinstance(data.get(key), dict):
            raise CheckpointError(f"checkpoint {path}: missing or invalid {key!r}")
    names = {f.name for f in dataclasses.fields(PointNet2Config)}
    unknown = sorted(set(data["config"]) - names)
    if unknown:
        raise CheckpointError(f"checkpoint {path}: unknown config keys {unknown}")
    try:
        cfg = PointNet2Config(**data["config"])
        model = PointNet2Seg(cfg)
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"checkpoint {path}: invalid config: {e}") from e
    sd = data["state_dict"]
    ref = model.state_dict()
    missing = sorted(set(ref) - set(sd))
    unexpected = sorted(set(sd) - set(ref))
    shapes = [f"{k}: file {tuple(sd[k].shape)} vs config {tuple(ref[k].shape)}"
              for k in ref if k in sd and (not isinstance(sd[k], torch.Tensor)
                                           or tuple(sd[k].shape) != tuple(ref[k].shape))]
    if missing or unexpected or shapes:
        parts = []
        if missing:
            parts.append(f"missing keys {missing[:5]}{' ...' if len(missing) > 5 else ''}")
        if unexpected:
            parts.append(f"unexpected keys {unexpected[:5]}{' ...' if len(unexpected) > 5 else ''}")
        if shapes:
            parts.append(f"shape mismatch {shapes[:3]}{' ...' if len(shapes) > 3 else ''}")
        raise CheckpointError(f"checkpoint {path}: state dict does not match its config "
                              f"({cfg.width}, {cfg.num_steps} steps): " + "; ".join(parts))
    model.load_state_dict(sd, strict=True)
    model.to(dev).eval()
    return model, cfg, data["extra"]


def resolve_device(name: str | torch.device = "auto") -> torch.device:
    """torch.device for a config value: "auto" = cuda when available else cpu; "cpu",
    "cuda", "cuda:1" ... as given (ValueError for an unknown name or cuda without a GPU)."""
    if isinstance(name, torch.device):
        return name
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        dev = torch.device(name)
    except (RuntimeError, TypeError) as e:
        raise ValueError(f"device must be 'auto', 'cpu' or 'cuda[:i]', got {name!r}") from e
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {name!r} requested but CUDA is not available (use 'auto' or 'cpu')")
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"device must be 'auto', 'cpu' or 'cuda[:i]', got {name!r}")
    return dev
