"""Curvature-suppression cross-entropy (CSCE) loss, paper Eq. 1-4 (docs/design.md §7).

    L_csce = (1 - k) L_ce + k (lambda_cs L_cs + L_ce),   k = 0 if epoch < n else 1

L_ce: mean cross-entropy over all labelled points of the batch (labels != ignore_index).
Optionally focal (Lin et al. 2017; not in the paper): with gamma > 0 each point's CE is scaled
by (1 - q_bj)^gamma, q_bj the softmax probability of its true class, so the points the net
already gets right (most of the floor, near treads) weigh little and the hard ones on both
sides (far sparse treads, and the landing strips and stair sides it calls tread) weigh most;
gamma = 0 is exactly L_ce.

L_cs (the differentiable form of Eq. 3): for cloud b, point j (unit normal N_bj), step
class i (1..K) and softmax probability p_bji of class i at point j,

    Nbar_bi = normalise( sum_{j : y_bj = i} N_bj )     (mean ground-truth normal of tread i)
    a_bi    = 1 if tread i has a ground-truth point with a valid normal in cloud b, else 0
    L_cs    = (1 / M) sum_b sum_{i=1..K} a_bi sum_j  v_bj p_bji (1 - (Nbar_bi . N_bj)^2)

with v_bj = 1 for points with a finite non-zero normal and a label (not ignore_index), and
M = sum_bj v_bj (the number of such points), so L_cs is a per-point mean like L_ce and lies
in [0, 1]. (1 - cos^2) is invariant to the normals' sign. A point whose normal is parallel to
its predicted tread's mean normal costs nothing (correct treads, and other treads: their
order is CE's job); a riser point (cos ~ 0) predicted as step i with probability p costs
~p/M, so the gradient pushes step probabilities on vertical surfaces down. The paper's
a = 0 "if step normal not exist" is a_bi: step classes absent from the ground truth of a
cloud carry no curvature term. Ground-truth normals should be oriented consistently within a
tread (exact normals, or estimated normals oriented towards the camera) so that the mean
does not cancel; Nbar is computed without gradient (it depends on labels and normals only).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from simstairs.validation import check_number

__all__ = ["csce_loss", "curvature_suppression"]


def curvature_suppression(probs: torch.Tensor, labels: torch.Tensor, normals: torch.Tensor,
                          valid: torch.Tensor) -> torch.Tensor:
    """L_cs of the module docstring. probs (B, N, C) softmax; labels (B, N) long;
    normals (B, N, 3); valid (B, N) bool (labelled points). Returns a scalar tensor."""
    c = probs.shape[-1]
    with torch.no_grad():
        nrm = normals.to(probs.dtype)
        norm = nrm.norm(dim=-1, keepdim=True)
        ok = valid & torch.isfinite(nrm).all(dim=-1) & (norm[..., 0] > 1e-12)
        unit = torch.where(ok.unsqueeze(-1), nrm / norm.clamp_min(1e-12), torch.zeros_like(nrm))
        lab = torch.where(ok, labels, torch.zeros_like(labels)).clamp(0, c - 1)
        onehot = F.one_hot(lab, c).to(probs.dtype) * ok.unsqueeze(-1).to(probs.dtype)
        sums = torch.einsum("bnc,bnd->bcd", onehot, unit)            # (B, C, 3)
        counts = onehot.sum(dim=1)                                   # (B, C)
        snorm = sums.norm(dim=-1, keepdim=True)
        present = (counts > 0) & (snorm[..., 0] > 1e-12)
        present[:, 0] = False                                        # class 0 is non-step
        nbar = sums / snorm.clamp_min(1e-12)
        cos = torch.einsum("bcd,bnd->bnc", nbar, unit)                # (B, N, C)
        pen = (1.0 - cos * cos) * present.unsqueeze(1).to(probs.dtype) * ok.unsqueeze(-1)
        m = ok.sum().clamp_min(1).to(probs.dtype)
    return (probs * pen).sum() / m


def csce_loss(logits: torch.Tensor, labels: torch.Tensor, normals: torch.Tensor, epoch: int,
              switch_epoch: int, lambda_cs: float = 1.0, ignore_index: int = -1,
              class_weight: torch.Tensor | None = None, point_weight: torch.Tensor | None = None,
              focal_gamma: float = 0.0) -> tuple[torch.Tensor, dict[str, float]]:
    """The CSCE loss of the module docstring.

    logits (B, N, C = K+1); labels (B, N) long in 0..K (ignore_index = unlabelled/padding);
    normals (B, N, 3) per-point normals (exact or estimated; NaN rows are skipped);
    epoch: current epoch (0-based); switch_epoch: n (k = 1 from epoch n on);
    lambda_cs: weight of L_cs. class_weight: optional (C,) per-class CE weights (L_ce is then
    the weighted mean, as torch's cross_entropy defines it). point_weight: optional (B, N)
    per-point CE weights w_bj >= 0 on top: L_ce = sum w_bj c_y ce_bj / sum w_bj c_y over the
    labelled points (c_y the class weight, 1 without class_weight), so all-ones point weights
    give exactly the L_ce without them. focal_gamma: gamma >= 0 of the focal factor
    (1 - q_bj)^gamma on each point's CE (q_bj its true class's probability); the normaliser
    stays sum w_bj c_y, so gamma = 0 is the plain (weighted) L_ce. Returns (loss, parts)
    with parts = {"ce", "cs", "k", "loss"} as python floats (cs is computed, without gradient, before the switch too, for
    logging). Before epoch n the loss is exactly L_ce.
    """
    if logits.dim() != 3 or labels.shape != logits.shape[:2] or normals.shape != (*logits.shape[:2], 3):
        raise ValueError(f"csce_loss: logits {tuple(logits.shape)}, labels {tuple(labels.shape)}, "
                         f"normals {tuple(normals.shape)} do not match (B, N, C), (B, N), (B, N, 3)")
    c = logits.shape[-1]
    labels = labels.long()
    valid = labels != ignore_index
    check_number(focal_gamma, "csce_loss: focal_gamma", ge=0)
    if point_weight is None and focal_gamma == 0.0:
        ce = F.cross_entropy(logits.reshape(-1, c), labels.reshape(-1), weight=class_weight,
                             ignore_index=ignore_index)
    else:
        if point_weight is None:
            point_weight = torch.ones_like(labels, dtype=logits.dtype)
        if point_weight.shape != labels.shape:
            raise ValueError(f"csce_loss: point_weight {tuple(point_weight.shape)} does not "
                             f"match labels {tuple(labels.shape)}")
        per = F.cross_entropy(logits.reshape(-1, c), labels.reshape(-1), weight=class_weight,
                              ignore_index=ignore_index, reduction="none")
        y = labels.reshape(-1).clamp(0, c - 1)
        cy = class_weight[y] if class_weight is not None else torch.ones_like(per)
        w = point_weight.reshape(-1).to(per.dtype) * valid.reshape(-1)
        den = (cy * w).sum().clamp_min(1e-12)
        if focal_gamma > 0.0:
            q = torch.gather(logits.reshape(-1, c).softmax(dim=-1), 1, y[:, None])[:, 0]
            per = per * (1.0 - q).clamp_min(0.0) ** focal_gamma
        ce = (per * w).sum() / den
    k = 1 if epoch >= switch_epoch else 0
    if k:
        cs = curvature_suppression(logits.float().softmax(dim=-1), labels, normals, valid)
        loss = ce + lambda_cs * cs
    else:
        with torch.no_grad():
            cs = curvature_suppression(logits.float().softmax(dim=-1), labels, normals, valid)
        loss = ce
    parts = {"ce": float(ce.detach()), "cs": float(cs.detach()), "k": float(k),
             "loss": float(loss.detach())}
    return loss, parts
