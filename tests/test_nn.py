"""PointNet++ net, numba sampling/grouping ops, checkpoints and the CSCE loss (CPU, small)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from simstairs.nn import ops
from simstairs.nn.loss import csce_loss, curvature_suppression
from simstairs.nn.pointnet2 import (CheckpointError, PointNet2Config, PointNet2Seg, load_checkpoint,
                                    predict_labels, prepare_inference, resolve_device,
                                    save_checkpoint, validate_config)

torch.set_num_threads(2)

TINY = dict(npoints=[128, 32, 8, 4], radii=[0.1, 0.2, 0.4, 0.8], nsample=16, input_points=512)


def tiny_cfg(**kw) -> PointNet2Config:
    d = dict(TINY, num_steps=4, width="lite")
    d.update(kw)
    return PointNet2Config(**d)


def synthetic_stairs(rng: np.random.Generator, n: int = 512, steps: int = 4, rise: float = 0.17,
                     going: float = 0.3, width: float = 0.8, jitter: float = 0.0):
    """A straight staircase, z up, ascending +x: floor (x in [-0.6, 0]), riser k at
    x = (k-1) * going, tread k at z = k * rise. Returns points (n, 3) float32, labels int16
    (tread k -> k), cls uint8 (1 floor, 2 tread, 3 riser), normals (n, 3), up."""
    parts = [("floor", 0.6 * width)] + [(("riser", k), rise * width) for k in range(1, steps + 1)] \
        + [(("tread", k), going * width) for k in range(1, steps + 1)]
    areas = np.array([a for _, a in parts])
    which = rng.choice(len(parts), n, p=areas / areas.sum())
    pts = np.zeros((n, 3))
    lab = np.zeros(n, np.int16)
    cls = np.zeros(n, np.uint8)
    nrm = np.zeros((n, 3))
    u, v = rng.random(n), rng.random(n)
    y = (v - 0.5) * width
    for i, (kind, _) in enumerate(parts):
        m = which == i
        if kind == "floor":
            pts[m] = np.c_[-0.6 * u[m], y[m], np.zeros(m.sum())]
            cls[m], nrm[m] = 1, (0, 0, 1)
        elif kind[0] == "riser":
            k = kind[1]
            pts[m] = np.c_[np.full(m.sum(), (k - 1) * going), y[m], (k - 1 + u[m]) * rise]
            cls[m], nrm[m] = 3, (-1, 0, 0)
        else:
            k = kind[1]
            pts[m] = np.c_[(k - 1 + u[m]) * going, y[m], np.full(m.sum(), k * rise)]
            cls[m], lab[m], nrm[m] = 2, k, (0, 0, 1)
    pts += rng.normal(0, jitter, pts.shape) if jitter else 0
    return pts.astype(np.float32), lab, cls, nrm.astype(np.float32), np.array([0.0, 0.0, 1.0])


def batch(rng, b=2, cfg=None, **kw):
    cfg = cfg or tiny_cfg()
    clouds = [synthetic_stairs(rng, n=cfg.input_points, steps=cfg.num_steps, **kw) for _ in range(b)]
    xyz = torch.from_numpy(np.stack([c[0] for c in clouds]))
    lab = torch.from_numpy(np.stack([c[1] for c in clouds]).astype(np.int64))
    nrm = torch.from_numpy(np.stack([c[3] for c in clouds]))
    idx = ops.collate_indices([ops.compute_indices(c[0], cfg) for c in clouds])
    return xyz, lab, nrm, idx


# --------------------------------------------------------------------------- ops vs brute force


def test_fps_is_farthest_from_previous_set():
    rng = np.random.default_rng(0)
    x = rng.random((400, 3)).astype(np.float32)
    sel = ops.farthest_point_sample(x, 60)
    assert sel[0] == 0 and len(np.unique(sel)) == 60
    d = ((x[:, None, :].astype(np.float64) - x[None, sel]) ** 2).sum(-1)  # (N, m)
    for k in range(1, 60):
        mind = d[:, :k].min(axis=1)
        assert mind[sel[k]] >= mind.max() - 1e-6


def test_ball_query_matches_brute_force():
    rng = np.random.default_rng(1)
    x = rng.random((500, 3)).astype(np.float32)
    c = x[ops.farthest_point_sample(x, 40)]
    r, ns = 0.2, 12
    got = ops.ball_query(x, c, r, ns)
    d2 = ((c[:, None, :].astype(np.float64) - x[None].astype(np.float64)) ** 2).sum(-1)
    assert not np.any(np.abs(d2 - r * r) < 1e-6)  # no ambiguous boundary points
    for i in range(len(c)):
        inside = np.flatnonzero(d2[i] < r * r)[:ns]
        want = np.concatenate([inside, np.full(ns - len(inside), inside[0])])
        np.testing.assert_array_equal(got[i], want)
        assert np.all(d2[i, got[i]] < r * r)
    # a centre far from every point gets its nearest point
    far = ops.ball_query(x, np.array([[5.0, 5.0, 5.0]], np.float32), 0.1, 4)
    assert np.all(far == np.argmin(((x - 5.0) ** 2).sum(1)))


def test_three_nn_exact():
    rng = np.random.default_rng(2)
    u = rng.random((300, 3)).astype(np.float32)
    k = rng.random((50, 3)).astype(np.float32)
    idx, w = ops.three_nn(u, k)
    d = np.sqrt(((u[:, None].astype(np.float64) - k[None]) ** 2).sum(-1))
    np.testing.assert_array_equal(idx, np.argsort(d, axis=1)[:, :3])
    np.testing.assert_allclose(w.sum(1), 1.0, rtol=1e-5)
    inv = 1.0 / (np.take_along_axis(d, idx, 1) + 1e-8)
    np.testing.assert_allclose(w, inv / inv.sum(1, keepdims=True), rtol=1e-4)
    idx2, w2 = ops.three_nn(u, k[:2])  # fewer than 3 known points
    assert np.all(w2[:, 2] == 0) and np.allclose(w2.sum(1), 1.0)


def _surface_cloud(rng, n=4096):
    """n points on three stair-like surfaces (a floor, a riser, a tread), a few cm of
    noise, a few far outliers: the clustered, anisotropic layout the grid kernels see."""
    u, v = rng.random(n), rng.random(n)
    part = rng.integers(0, 3, n)
    pts = np.where(part[:, None] == 0, np.c_[3 * u, v * 2, np.zeros(n)],
                   np.where(part[:, None] == 1, np.c_[np.full(n, 3.0), v * 2, 0.2 * u],
                            np.c_[3 + 0.3 * u, v * 2, np.full(n, 0.2)]))
    pts += rng.normal(0, 0.01, pts.shape)
    pts[:20] += rng.normal(0, 3, (20, 3))
    return pts.astype(np.float32)


def test_grid_ball_query_and_three_nn_equal_brute_force_kernels():
    # the grid kernels (used when N x M >= 2^18) must give the brute-force kernels' result
    rng = np.random.default_rng(11)
    for trial in range(3):
        x = _surface_cloud(rng)
        c = np.ascontiguousarray(x[ops.farthest_point_sample(x, 1024)])
        for r, ns in ((0.1, 32), (0.25, 16), (0.03, 8)):
            got = ops.ball_query(x, c, r, ns)
            np.testing.assert_array_equal(got, ops._ball_query_kernel(x, c, r, ns))
        idx, w = ops.three_nn(x, c)
        bidx, bw = ops._three_nn_kernel(x, c)
        np.testing.assert_array_equal(idx, bidx)
        np.testing.assert_array_equal(w, bw)
    # against float64 numpy too, on a subset of the rows
    d2 = ((c[:50, None, :].astype(np.float64) - x[None].astype(np.float64)) ** 2).sum(-1)
    got = ops.ball_query(x, c[:50].copy(), 0.1, 32)  # 4096 x 50: the brute-force path
    for i in range(50):
        inside = np.flatnonzero(d2[i] < 0.01)[:32]
        np.testing.assert_array_equal(got[i, :len(inside)], inside)
    # centres away from every point (nearest-point fallback) and queries outside the known
    # points' box, through the grid path
    far = np.concatenate([c, np.array([[50.0, 50.0, 50.0], [-9.0, 1.0, 0.1]], np.float32)])
    np.testing.assert_array_equal(ops.ball_query(x, far, 0.1, 4),
                                  ops._ball_query_kernel(x, far, 0.1, 4))
    q = (rng.normal(size=(600, 3)) * 20).astype(np.float32)
    np.testing.assert_array_equal(ops.three_nn(q, c)[0], ops._three_nn_kernel(q, c)[0])
    # a cell table that would exceed 2^22 cells at the radius: coarser cells, same result
    wide = x * np.float32(300.0)
    cw = np.ascontiguousarray(wide[:1024])
    np.testing.assert_array_equal(ops.ball_query(wide, cw, 0.05, 8),
                                  ops._ball_query_kernel(wide, cw, 0.05, 8))
    np.testing.assert_array_equal(ops.three_nn(wide, cw)[0], ops._three_nn_kernel(wide, cw)[0])
    # exact ties (duplicated known points): the lower index first, as the brute force does
    dup = np.concatenate([c, c[:300]])
    np.testing.assert_array_equal(ops.three_nn(x, dup)[0], ops._three_nn_kernel(x, dup)[0])


def test_compute_indices_shapes_collate_and_rotation_invariance():
    rng = np.random.default_rng(3)
    cfg = tiny_cfg()
    x = synthetic_stairs(rng, 512)[0]
    ci = ops.compute_indices(x, cfg)
    sizes = [512] + cfg.npoints
    for l in range(4):
        assert ci.fps[l].shape == (sizes[l + 1],) and ci.fps[l].max() < sizes[l]
        assert ci.group[l].shape == (sizes[l + 1], cfg.nsample) and ci.group[l].max() < sizes[l]
        assert ci.interp_idx[l].shape == (sizes[l], 3) and ci.interp_idx[l].max() < sizes[l + 1]
    # rotation about up (z here) and a translation leave the indices valid
    a = 0.7
    rot = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    ci2 = ops.compute_indices((x @ rot.T + [0.3, -1.0, 0.2]).astype(np.float32), cfg)
    for l in range(4):
        assert (ci.fps[l] == ci2.fps[l]).mean() > 0.95
    bi = ops.collate_indices([ci, ci])
    assert bi.sizes == (512, 128, 32, 8, 4) and bi.batch == 2
    assert bi.fps[0].shape == (256,) and int(bi.fps[0][128:].min()) >= 512
    assert bi.group[1].shape == (2 * 32 * cfg.nsample,) and int(bi.group[1][32 * cfg.nsample:].min()) >= 128
    assert bi.interp_idx[0].shape == (2 * 512 * 3,) and bi.interp_w[0].shape == (2, 512, 3)
    with pytest.raises(ValueError, match="level sizes"):
        ops.collate_indices([ci, ops.compute_indices(x[:300], tiny_cfg(npoints=[64, 16, 8, 4]))])
    with pytest.raises(ValueError, match="npoints"):
        ops.compute_indices(x[:100], cfg)


def test_ops_import_without_torch():
    import subprocess
    import sys

    code = "import sys, simstairs.nn.ops; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[1])


def test_estimate_normals_matches_eigh_and_faces_the_camera():
    from scipy.spatial import cKDTree

    from simstairs.nn.ops import estimate_normals

    rng = np.random.default_rng(11)
    # a noisy tilted plane 2 m ahead, a sphere patch, and axis-aligned degenerate rows
    plane = np.c_[rng.uniform(-1, 1, (800, 2)), np.full(800, 2.0)]
    plane[:, 2] += 0.3 * plane[:, 0] + rng.normal(0, 0.003, 800)
    d = rng.normal(size=(800, 3))
    sphere = 0.5 * d / np.linalg.norm(d, axis=1, keepdims=True) + [0.0, 0.0, 3.0]
    pts = np.vstack([plane, sphere])
    got = estimate_normals(pts)
    _, idx = cKDTree(pts).query(pts, k=16)
    nb = pts[idx]
    x = nb - nb.mean(axis=1, keepdims=True)
    ref = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))[1][:, :, 0]
    ref[np.einsum("ij,ij->i", ref, pts) > 0] *= -1
    assert got.dtype == np.float32 and got.shape == pts.shape
    assert np.allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-5)
    assert np.min(np.sum(got * ref, axis=1)) > 0.99999
    assert np.all(np.sum(got * pts, axis=1) <= 1e-6)  # towards the camera at the origin
    true_plane = np.array([0.3, 0.0, -1.0]) / np.linalg.norm([0.3, 0.0, -1.0])
    assert np.median(got[:800] @ true_plane) > 0.999
    assert estimate_normals(np.zeros((0, 3))).shape == (0, 3)


def test_voxel_select_count_and_spread():
    rng = np.random.default_rng(4)
    x = synthetic_stairs(rng, 3000)[0]
    sel = ops.voxel_select(x, 512, rng)
    assert sel.shape == (512,) and len(np.unique(sel)) == 512
    assert np.array_equal(ops.voxel_select(x[:100], 512, rng), np.arange(100))


def test_range_select_favours_far_points_without_repeats():
    from simstairs.nn.pointnet2 import select_input

    rng = np.random.default_rng(5)
    # a camera's cloud: as many points per metre of range band, near band 1-2 m, far 4-5 m;
    # weights r^2 keep far points ~ (4.5 / 1.5)^2 = 9x as often as near ones
    r = np.concatenate([rng.uniform(1, 2, 3000), rng.uniform(4, 5, 3000)])
    d = rng.normal(size=(6000, 3))
    x = (d / np.linalg.norm(d, axis=1, keepdims=True) * r[:, None]).astype(np.float32)
    sel = ops.range_select(x, 1000, rng)
    assert sel.shape == (1000,) and len(np.unique(sel)) == 1000 and np.all(np.diff(sel) > 0)
    far = (sel >= 3000).sum()
    assert 800 < far < 950, far  # uniform draws would give ~500
    assert np.array_equal(ops.range_select(x[:10], 20, rng), np.arange(10))
    # same seed, same selection; every sampling gives target sorted unique indices
    assert np.array_equal(ops.range_select(x, 1000, np.random.default_rng(1)),
                          ops.range_select(x, 1000, np.random.default_rng(1)))
    for s in ("random", "range", "voxel"):
        got = select_input(x, 700, s, np.random.default_rng(2))
        assert got.shape == (700,) and np.all(np.diff(got) > 0), s


# --------------------------------------------------------------------------- the net


@pytest.mark.parametrize("width,normals,dropout", [("lite", False, 0.0), ("ssg", True, 0.3)])
def test_forward_shapes_and_gradients(width, normals, dropout):
    rng = np.random.default_rng(5)
    cfg = tiny_cfg(width=width, use_normals=normals, dropout=dropout)
    model = PointNet2Seg(cfg)
    xyz, lab, nrm, idx = batch(rng, 2, cfg)
    out = model(xyz, idx, nrm if normals else None)
    assert out.shape == (2, 512, 5) and out.dtype == torch.float32
    F.cross_entropy(out.reshape(-1, 5), lab.reshape(-1)).backward()
    for name, p in model.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
    assert sum(float(p.grad.abs().sum()) > 0 for p in model.parameters()) == len(list(model.parameters()))
    with pytest.raises(ValueError):
        model(xyz, idx, None if normals else nrm)
    with pytest.raises(ValueError, match="indices"):
        model(xyz[:1], idx, nrm[:1] if normals else None)


def test_parameter_counts_match_perf_notes():
    full = sum(p.numel() for p in PointNet2Seg(PointNet2Config()).parameters())
    lite = sum(p.numel() for p in PointNet2Seg(PointNet2Config(width="lite")).parameters())
    assert 0.9e6 < full < 1.0e6 and 0.22e6 < lite < 0.26e6


def test_config_validation():
    validate_config(PointNet2Config())
    for bad in (dict(width="big"), dict(num_steps=0), dict(npoints=[256, 512], radii=[0.1, 0.2]),
                dict(radii=[0.1, 0.2]), dict(input_points=512), dict(dropout=1.0),
                dict(order="depth")):
        with pytest.raises(ValueError):
            validate_config(PointNet2Config(**bad))


def test_overfit_one_batch():
    torch.manual_seed(0)
    rng = np.random.default_rng(6)
    cfg = tiny_cfg()
    model = PointNet2Seg(cfg)
    xyz, lab, nrm, idx = batch(rng, 4, cfg, jitter=0.003)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    first = None
    for it in range(150):
        out = model(xyz, idx)
        loss, parts = csce_loss(out, lab, nrm, epoch=it, switch_epoch=75)
        opt.zero_grad()
        loss.backward()
        opt.step()
        first = parts["ce"] if first is None else first
    model.eval()
    with torch.no_grad():
        out = model(xyz, idx)
    final = float(F.cross_entropy(out.reshape(-1, 5), lab.reshape(-1)))
    acc = float((out.argmax(-1) == lab).float().mean())
    assert final < first / 5, (first, final)
    assert acc > 0.9, acc


# --------------------------------------------------------------------------- inference


def test_prepare_inference_and_predict_labels():
    rng = np.random.default_rng(7)
    cfg = tiny_cfg()
    model = PointNet2Seg(cfg)
    pts = synthetic_stairs(rng, 2000)[0]
    sel, ci = prepare_inference(pts, cfg, np.random.default_rng(0))
    assert sel.shape == (512,) and ci.num_points == 512 and sel.max() < 2000
    lab = predict_labels(model, pts, cfg, "cpu", np.random.default_rng(0))
    assert lab.shape == (2000,) and lab.dtype == np.int16 and lab.min() >= 0 and lab.max() <= 4
    # labels of selected points are the net's own; all others copy their nearest selected one
    assert np.array_equal(lab, predict_labels(model, pts, cfg, "cpu", np.random.default_rng(0)))
    small = predict_labels(model, pts[:300], cfg, "cpu", np.random.default_rng(0))
    assert small.shape == (300,)
    assert model.training  # restored
    ncfg = tiny_cfg(use_normals=True)
    assert predict_labels(PointNet2Seg(ncfg), pts, ncfg).shape == (2000,)
    assert predict_labels(model, np.zeros((0, 3)), cfg).shape == (0,)


def test_predict_labels_threaded_equals_one_after_the_other():
    # the normals / KD-tree thread and the reuse of its tree for the label transfer give
    # what prepare_inference -> estimate_normals -> net -> nearest selected point gives
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(12)
    cfg = tiny_cfg(use_normals=True, num_steps=1)
    model = PointNet2Seg(cfg).eval()
    pts = synthetic_stairs(rng, 3000, jitter=0.005)[0]
    sel, ci = prepare_inference(pts, cfg, np.random.default_rng(3))
    xyz = pts[sel]
    args = (torch.from_numpy(xyz)[None], ops.collate_indices([ci]),
            torch.from_numpy(ops.estimate_normals(xyz))[None])
    with torch.inference_mode():
        d = model(*args)[0]
        with torch.no_grad():  # a bias that makes about half of the points class 1
            model.head[-1].bias[1] += float((d[:, 0] - d[:, 1]).median())
        logits = model(*args)
    lab_sel = logits[0].argmax(-1).numpy().astype(np.int16)
    want = lab_sel[cKDTree(xyz).query(pts, k=1)[1]]
    got = predict_labels(model, pts, cfg, "cpu", np.random.default_rng(3))
    assert len(np.unique(want)) > 1
    np.testing.assert_array_equal(got, want)

    # the overlapped normals equal estimate_normals whatever the split between the threads
    # (chunks of 1 to all points), with the caller's work done and its errors raised
    for chunk in (1, 37, 4096):
        done, nrm, tree = ops.normals_and_tree_beside(xyz, lambda: "done", 16, chunk)
        assert done == "done" and tree.n == len(xyz)
        np.testing.assert_array_equal(nrm, ops.estimate_normals(xyz))
    assert ops.normals_and_tree_beside(xyz, lambda: 1, 0)[1] is None  # the tree only
    assert ops.normals_and_tree_beside(np.zeros((0, 3)), lambda: 1, 0)[1:] == (None, None)

    def boom():
        raise RuntimeError("work failed")

    with pytest.raises(RuntimeError, match="work failed"):
        ops.normals_and_tree_beside(xyz, boom)
    with pytest.raises(ValueError):  # an error in the second thread (a KD-tree of NaNs)
        ops.normals_and_tree_beside(np.full((10, 3), np.nan), lambda: 1)


def test_predict_labels_passes_average_the_subsets_probabilities():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(14)
    cfg = tiny_cfg(num_steps=1)
    model = PointNet2Seg(cfg).eval()
    pts = synthetic_stairs(rng, 3000, jitter=0.005)[0]

    def pass_probs(r):  # one pass as predict_labels runs it, probabilities on all points
        sel, ci = prepare_inference(pts, cfg, r)
        with torch.inference_mode():
            p = torch.softmax(model(torch.from_numpy(pts[sel])[None],
                                    ops.collate_indices([ci]))[0], -1).numpy()
        return p[cKDTree(pts[sel]).query(pts, k=1)[1]]

    sel, ci = prepare_inference(pts, cfg, np.random.default_rng(5))
    with torch.inference_mode():
        lg = model(torch.from_numpy(pts[sel])[None], ops.collate_indices([ci]))[0]
    with torch.no_grad():  # a bias that makes about half of the points class 1
        model.head[-1].bias[1] += float((lg[:, 0] - lg[:, 1]).median())
    r = np.random.default_rng(5)
    p1, p2, p3 = pass_probs(r), pass_probs(r), pass_probs(r)
    want = (p1 + p2 + p3).argmax(1)
    got = predict_labels(model, pts, cfg, "cpu", np.random.default_rng(5), passes=3)
    assert 0.05 < want.mean() < 0.95
    np.testing.assert_array_equal(got, want)
    # one pass: the argmax of that pass alone (the default)
    one = predict_labels(model, pts, cfg, "cpu", np.random.default_rng(5))
    np.testing.assert_array_equal(one, p1.argmax(1))
    assert (one != got).any()  # the other subsets changed some labels
    for bad in (0, 2.0, True):
        with pytest.raises(ValueError, match="passes"):
            predict_labels(model, pts, cfg, "cpu", passes=bad)
    from simstairs.segmenters import SegmenterError, get_segmenter

    with pytest.raises(SegmenterError, match="only segmenter=pointnet2"):
        get_segmenter("oracle", passes=2)
    with pytest.raises(SegmenterError, match="passes"):
        get_segmenter("pointnet2", passes=0)


@pytest.mark.parametrize("width,normals", [("lite", True), ("ssg", False)])
def test_fuse_for_inference_keeps_the_logits(width, normals, tmp_path):
    from simstairs.nn.pointnet2 import fuse_for_inference

    rng = np.random.default_rng(13)
    cfg = tiny_cfg(width=width, use_normals=normals)
    model = PointNet2Seg(cfg)
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():  # own weights (not the global RNG's), non-trivial BN statistics
        for prm in model.parameters():
            prm.copy_(torch.randn(prm.shape, generator=gen) * 0.5)
        for mod in model.modules():
            if isinstance(mod, torch.nn.BatchNorm1d):
                c = mod.num_features
                mod.running_mean.copy_(torch.randn(c, generator=gen))
                mod.running_var.copy_(torch.rand(c, generator=gen) + 0.2)
                mod.weight.copy_(torch.randn(c, generator=gen))
                mod.bias.copy_(torch.randn(c, generator=gen))
    model.train()
    xyz, _, nrm, idx = batch(rng, b=2, cfg=cfg)
    fused = fuse_for_inference(model)
    assert model.training  # the original is left as it was
    assert not any(isinstance(m, torch.nn.BatchNorm1d) for m in fused.modules())
    model.eval()
    feats = nrm if normals else None
    with torch.inference_mode():
        want, got = model(xyz, idx, feats), fused(xyz, idx, feats)
    scale = float(want.abs().max())
    assert scale > 1.0
    np.testing.assert_allclose(got.numpy(), want.numpy(), atol=1e-4 * scale)
    with pytest.raises(ValueError, match="fuse_for_inference"):
        save_checkpoint(tmp_path / "f.pt", fused, cfg)
    # the folded layers keep the model's dtype (and device)
    f64 = fuse_for_inference(model.double())
    assert all(p.dtype == torch.float64 for p in f64.parameters())


def test_predict_labels_height_order_renumbers_the_nets_treads():
    from dataclasses import replace

    from simstairs.ordering import order_by_height

    rng = np.random.default_rng(8)
    cfg = tiny_cfg()
    model = PointNet2Seg(cfg)
    with torch.no_grad():  # a net that calls most points tread: a non-trivial mask
        model.head[-1].bias[1:] += 5.0
    pts = synthetic_stairs(rng, 2000)[0]
    net = predict_labels(model, pts, cfg, "cpu", np.random.default_rng(0))
    hcfg = replace(cfg, order="height")
    got = predict_labels(model, pts, hcfg, "cpu", np.random.default_rng(0))
    assert (net > 0).mean() > 0.5
    assert np.array_equal(got, order_by_height(pts, net > 0))


def test_resolve_device():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError):
        resolve_device("tpu0")


# --------------------------------------------------------------------------- checkpoints


def _trained_model(cfg):
    torch.manual_seed(1)
    model = PointNet2Seg(cfg)
    xyz, lab, nrm, idx = batch(np.random.default_rng(8), 2, cfg)
    opt = torch.optim.Adam(model.parameters(), 1e-3)
    for _ in range(2):
        loss = F.cross_entropy(model(xyz, idx).reshape(-1, 5), lab.reshape(-1))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model.eval(), opt, (xyz, idx)


def test_checkpoint_round_trip(tmp_path):
    cfg = tiny_cfg()
    model, opt, (xyz, idx) = _trained_model(cfg)
    extra = {"epoch": 3, "metrics": {"miou": np.float64(0.5), "hist": np.arange(3)},
             "optimizer": opt.state_dict(), "train": {"lr": 1e-3, "augment": [{"name": "rgp"}]}}
    path = save_checkpoint(tmp_path / "ck" / "model.pt", model, cfg, extra)
    assert path.is_file() and [p.name for p in path.parent.iterdir()] == ["model.pt"]
    model2, cfg2, extra2 = load_checkpoint(path)
    assert cfg2 == cfg and not model2.training
    assert extra2["epoch"] == 3 and extra2["metrics"]["miou"] == 0.5
    assert torch.equal(extra2["metrics"]["hist"], torch.arange(3))
    opt2 = torch.optim.Adam(model2.parameters(), 1e-3)
    opt2.load_state_dict(extra2["optimizer"])
    with torch.no_grad():
        assert torch.equal(model(xyz, idx), model2(xyz, idx))
    with pytest.raises(TypeError, match="extra"):
        save_checkpoint(tmp_path / "bad.pt", model, cfg, {"obj": object()})
    assert not (tmp_path / "bad.pt").exists()


def test_checkpoint_errors_name_the_file(tmp_path):
    cfg = tiny_cfg()
    model, _, _ = _trained_model(cfg)
    good = save_checkpoint(tmp_path / "good.pt", model, cfg, {})
    raw = good.read_bytes()

    trunc = tmp_path / "trunc.pt"
    trunc.write_bytes(raw[: len(raw) // 2])
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(np.random.default_rng(0).bytes(4000))
    for p in (trunc, garbage, tmp_path / "missing.pt"):
        with pytest.raises(CheckpointError, match=p.name):
            load_checkpoint(p)

    data = torch.load(good, weights_only=True)
    data["config"]["width"] = "ssg"  # state dict of a lite net under an ssg config
    mism = tmp_path / "mismatch.pt"
    torch.save(data, mism)
    with pytest.raises(CheckpointError, match=r"mismatch\.pt.*shape mismatch"):
        load_checkpoint(mism)

    data = torch.load(good, weights_only=True)
    key = next(iter(data["state_dict"]))
    del data["state_dict"][key]
    data["state_dict"]["bogus.weight"] = torch.zeros(1)
    miss = tmp_path / "missing_keys.pt"
    torch.save(data, miss)
    with pytest.raises(CheckpointError, match=r"missing_keys\.pt.*missing keys.*unexpected keys"):
        load_checkpoint(miss)

    other = tmp_path / "other.pt"
    torch.save({"state_dict": {}}, other)
    with pytest.raises(CheckpointError, match="other.pt"):
        load_checkpoint(other)
    assert issubclass(CheckpointError, ValueError)


# --------------------------------------------------------------------------- CSCE loss


def _riser_tread_batch():
    rng = np.random.default_rng(9)
    pts, lab, cls, nrm, _ = synthetic_stairs(rng, 400)
    return (torch.from_numpy(lab.astype(np.int64))[None], torch.from_numpy(nrm)[None],
            torch.from_numpy(cls)[None])


def test_csce_equals_ce_before_switch():
    lab, nrm, _ = _riser_tread_batch()
    logits = torch.randn(1, lab.shape[1], 5)
    loss, parts = csce_loss(logits, lab, nrm, epoch=4, switch_epoch=5)
    assert torch.equal(loss, F.cross_entropy(logits.reshape(-1, 5), lab.reshape(-1)))
    assert parts["k"] == 0 and parts["cs"] > 0
    loss1, parts1 = csce_loss(logits, lab, nrm, epoch=5, switch_epoch=5, lambda_cs=2.0)
    assert parts1["k"] == 1
    assert torch.allclose(loss1, loss + 2.0 * parts1["cs"])


def test_csce_point_weights():
    lab, nrm, _ = _riser_tread_batch()
    logits = torch.randn(1, lab.shape[1], 5, dtype=torch.float64)
    cw = torch.tensor([1.0, 2.0, 2.0, 3.0, 3.0], dtype=torch.float64)
    plain, _ = csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, class_weight=cw)
    ones, _ = csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, class_weight=cw,
                        point_weight=torch.ones(lab.shape, dtype=torch.float64))
    assert torch.allclose(plain, ones, rtol=1e-12)
    # the exact weighted mean: sum w c_y ce / sum w c_y
    w = torch.rand(lab.shape, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    got, _ = csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, class_weight=cw, point_weight=w)
    ce = -logits[0].log_softmax(-1)[torch.arange(lab.shape[1]), lab[0]]
    cy = cw[lab[0]]
    assert math.isclose(float(got), float((w[0] * cy * ce).sum() / (w[0] * cy).sum()),
                        rel_tol=1e-12)
    with pytest.raises(ValueError, match="point_weight"):
        csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, point_weight=w[:, :10])


def test_csce_focal_factor():
    lab, nrm, _ = _riser_tread_batch()
    logits = torch.randn(1, lab.shape[1], 5, dtype=torch.float64,
                         generator=torch.Generator().manual_seed(1))
    cw = torch.tensor([1.0, 2.0, 2.0, 3.0, 3.0], dtype=torch.float64)
    w = torch.rand(lab.shape, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    plain, _ = csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, class_weight=cw)
    g0, _ = csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, class_weight=cw, focal_gamma=0.0)
    assert torch.equal(plain, g0)
    # sum w c_y (1 - q)^gamma ce / sum w c_y, q = softmax probability of the true class
    got, _ = csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, class_weight=cw,
                       point_weight=w, focal_gamma=2.0)
    logq = logits[0].log_softmax(-1)[torch.arange(lab.shape[1]), lab[0]]
    cy = cw[lab[0]]
    want = (w[0] * cy * (1 - logq.exp()) ** 2 * -logq).sum() / (w[0] * cy).sum()
    assert math.isclose(float(got), float(want), rel_tol=1e-12)
    # an easy point (its class at q ~ 1) costs ~nothing, a wrong one nearly its full CE
    easy = torch.zeros(1, 2, 2, dtype=torch.float64)
    easy[0, 0, 0], easy[0, 1, 1] = 8.0, 8.0           # true class 0: point 0 right, 1 wrong
    y2, n2 = torch.zeros(1, 2, dtype=torch.long), torch.zeros(1, 2, 3, dtype=torch.float64)
    for i, frac in ((0, 1e-6), (1, 0.99)):
        one = torch.zeros(1, 2, dtype=torch.float64)
        one[0, i] = 1.0
        f, _ = csce_loss(easy, y2, n2, 0, 5, point_weight=one, focal_gamma=2.0)
        c, _ = csce_loss(easy, y2, n2, 0, 5, point_weight=one)
        assert (f / c < frac) if i == 0 else (f / c > frac)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="focal_gamma"):
            csce_loss(logits, lab, nrm, epoch=0, switch_epoch=5, focal_gamma=bad)


def test_csce_matches_formula():
    lab, nrm, _ = _riser_tread_batch()
    logits = torch.randn(1, lab.shape[1], 5, dtype=torch.float64)
    p = logits.softmax(-1)[0].numpy()
    y, n = lab[0].numpy(), nrm[0].numpy().astype(np.float64)
    total = 0.0
    for i in range(1, 5):
        if not np.any(y == i):
            continue
        nb = n[y == i].sum(0)
        nb /= np.linalg.norm(nb)
        total += (p[:, i] * (1 - (n @ nb) ** 2)).sum()
    got = curvature_suppression(logits.softmax(-1), lab, nrm.double(), lab >= 0)
    assert math.isclose(float(got), total / len(y), rel_tol=1e-9)


def test_csce_penalises_step_on_risers_and_gradient_lowers_them():
    lab, nrm, cls = _riser_tread_batch()
    n = lab.shape[1]
    riser = cls[0] == 3
    tread = cls[0] == 2

    def logits_predicting_step_on(mask):
        lg = torch.full((1, n, 5), -4.0)
        lg[0, :, 0] = 0.0
        lg[0, mask, 1] = 4.0  # confident "step 1" on the masked points
        return lg

    _, on_riser = csce_loss(logits_predicting_step_on(riser), lab, nrm, 10, 5)
    _, on_tread = csce_loss(logits_predicting_step_on(tread), lab, nrm, 10, 5)
    assert on_riser["cs"] > 5 * on_tread["cs"]

    # no step in the ground truth: no curvature term at all
    assert float(curvature_suppression(torch.rand(1, n, 5), torch.zeros_like(lab), nrm,
                                       lab >= 0)) == 0.0
    lg = torch.zeros(1, n, 5, requires_grad=True)
    cs = curvature_suppression(lg.softmax(-1), lab, nrm, lab >= 0)
    cs.backward()
    with torch.no_grad():
        after = (lg - 50.0 * lg.grad).softmax(-1)[0, :, 1:].sum(-1)
        before = lg.softmax(-1)[0, :, 1:].sum(-1)
    assert torch.all(after[riser] < before[riser])
    assert (after[riser] - before[riser]).mean() < (after[tread] - before[tread]).mean()
