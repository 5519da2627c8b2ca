"""Gram-matrix style transfer by optimisation (Holden et al. 2016/2017), the baseline Res-LGAN is compared to.

Instead of a feed-forward generator, the motion itself is optimised: starting from the content
clip, Adam moves its (normalised) features so that the Gram matrices of the refine net's encoder
activations match those of the style exemplars (style), while the activations themselves stay close
to the content's (content) and the same physical constraints as the GAN's reconstruction loss hold
(root velocities, root trajectory, canonical bone lengths, joint velocities). A Gram matrix averages
over time, so it captures which feature channels co-occur (the "texture" of a motion) and not when.

``gram_style_distance`` is the same style term as a plain number, used by evaluation as the "Gram
style distance" of any method's output to a style's real clips.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from torch import nn

from reslgan.train import losses

#: Constraint weights: the GAN's default reconstruction weights (``reslgan.train``), except bone length. The
#: GAN's 100 (on squared metres) lets this optimisation stretch bones by ~10 cm; 1e4 keeps them within a few mm
#: (measured on CMU 12_01 towards a Bandai "tired" walk, 200 iterations at lr 0.03: 2.8 mm max, 0.1 mm mean).
DEFAULT_CONSTRAINTS = {"root_velocity": 1.0, "trajectory": 0.1, "bone_length": 1e4, "joint_velocity": 0.05}


def _refine_net(refine_model) -> nn.Module:
    """The RefineNet itself, also when given a ``TrainedRefine`` / ``TrainedModel`` wrapper."""
    net = getattr(refine_model, "refine", refine_model)
    if not hasattr(net, "encode"):
        raise TypeError(f"need a refine net with an encode() method, got {type(refine_model).__name__}")
    return net


def gram_matrix(acts: torch.Tensor | Sequence[torch.Tensor]) -> torch.Tensor | list[torch.Tensor]:
    """Gram matrices ``A A^T / T`` (B, C, C) of activations (B, C, T); a list gives a list (one per level)."""
    if isinstance(acts, torch.Tensor):
        if acts.dim() != 3:
            raise ValueError(f"activations must be (B, C, T), got {tuple(acts.shape)}")
        return acts @ acts.transpose(1, 2) / acts.shape[-1]
    return [gram_matrix(a) for a in acts]


def _standardised(features: np.ndarray, mean: np.ndarray, std: np.ndarray) -> torch.Tensor:
    f = np.asarray(features, dtype=np.float32)
    if f.ndim != 2 or f.shape[1] != np.shape(mean)[-1] or f.shape[0] < 2:
        raise ValueError(f"features must be (T >= 2, {np.shape(mean)[-1]}), got {f.shape}")
    return torch.as_tensor((f - np.asarray(mean, np.float32)) / np.asarray(std, np.float32))[None]


@torch.no_grad()
def style_grams(refine_model, mean: np.ndarray, std: np.ndarray, exemplars: Sequence[np.ndarray]) -> list[torch.Tensor]:
    """Mean Gram matrix (C, C) per encoder level over style exemplars (unnormalised (T_i, 66) each)."""
    if len(exemplars) == 0:
        raise ValueError("need at least one style exemplar")
    net = _refine_net(refine_model)
    total: list[torch.Tensor] | None = None
    for ex in exemplars:
        grams = [g[0] for g in gram_matrix(net.encode(_standardised(ex, mean, std)))]
        total = grams if total is None else [a + b for a, b in zip(total, grams, strict=True)]
    return [g / len(exemplars) for g in total]


def _style_term(grams: list[torch.Tensor], targets: list[torch.Tensor]) -> torch.Tensor:
    """Mean over levels of the squared relative Frobenius distance ``|G - T|^2 / |T|^2``."""
    parts = [((g - t) ** 2).sum() / (t**2).sum().clamp_min(1e-12) for g, t in zip(grams, targets, strict=True)]
    return torch.stack(parts).mean()


class GramStyle:
    """A style's mean Gram matrices, computed once, and the Gram style distance of any clip to them.

    Per encoder level ``|G_a - mean_b G_b|_F / |mean_b G_b|_F``, averaged over levels: 0 for the same
    channel statistics, ~1 for unrelated ones. Scale-free, so levels of different widths weigh the same.
    """

    def __init__(self, refine_model, mean: np.ndarray, std: np.ndarray, exemplars: Sequence[np.ndarray]) -> None:
        self.net = _refine_net(refine_model)
        self.mean, self.std = mean, std
        with _eval_mode(self.net):
            self.targets = style_grams(self.net, mean, std, exemplars)

    @torch.no_grad()
    def distance(self, features: np.ndarray) -> float:
        """Relative Gram distance of a clip (T, 66) (unnormalised features) to this style."""
        with _eval_mode(self.net):
            grams = [g[0] for g in gram_matrix(self.net.encode(_standardised(features, self.mean, self.std)))]
        dist = [torch.linalg.norm(g - t) / torch.linalg.norm(t).clamp_min(1e-12)
                for g, t in zip(grams, self.targets, strict=True)]  # fmt: skip
        return float(torch.stack(dist).mean())


@contextmanager
def _eval_mode(net: nn.Module) -> Iterator[None]:
    was_training = net.training
    net.eval()
    try:
        yield
    finally:
        net.train(was_training)


def gram_style_distance(
    refine_model, mean: np.ndarray, std: np.ndarray, features_a: np.ndarray, features_b_list: Sequence[np.ndarray]
) -> float:
    """Relative Gram distance of clip ``a`` (T, 66) to the mean Gram of clips ``b`` (see ``GramStyle``)."""
    return GramStyle(refine_model, mean, std, features_b_list).distance(features_a)


def gram_stylize(
    refine_model,
    mean: np.ndarray,
    std: np.ndarray,
    content_features: np.ndarray,
    style_exemplars: Sequence[np.ndarray],
    fps: float,
    *,
    iterations: int = 300,
    lr: float = 0.03,
    content_weight: float = 1.0,
    style_weight: float = 1.0,
    constraint_weights: dict[str, float] | None = None,
    seed: int = 0,
    init_noise: float = 0.0,
    history: list[float] | None = None,
) -> np.ndarray:
    """Stylised features (T, 66) float64: the content clip optimised towards the exemplars' Gram matrices.

    Loss = style_weight * style term (see ``gram_style_distance``, squared) + content_weight * relative
    squared distance of the encoder activations to the content's + the GAN's reconstruction terms
    against the content with ``constraint_weights`` (default ``DEFAULT_CONSTRAINTS``). Adam on the
    normalised features; the refine net stays frozen. ``init_noise`` (normalised units, drawn from
    ``seed``) perturbs the start; with the default 0 the result is deterministic anyway (CPU, same
    threads). ``history``, when a list, receives the style term per iteration.
    """
    net = _refine_net(refine_model)
    weights = dict(DEFAULT_CONSTRAINTS if constraint_weights is None else constraint_weights)
    unknown = set(weights) - set(losses.RECONSTRUCTION_TERMS)
    if unknown:
        raise ValueError(f"unknown constraint(s) {sorted(unknown)}; known: {', '.join(losses.RECONSTRUCTION_TERMS)}")
    generator = torch.Generator().manual_seed(int(seed))
    was_training = net.training
    requires = [p.requires_grad for p in net.parameters()]
    net.eval().requires_grad_(False)
    try:
        content = _standardised(content_features, mean, std)
        targets = style_grams(net, mean, std, style_exemplars)
        with torch.no_grad():
            content_acts = net.encode(content)
        recon = losses.ReconstructionLoss(mean, std, fps)
        start = content + init_noise * torch.randn(content.shape, generator=generator) if init_noise else content
        x = nn.Parameter(start.clone())
        opt = torch.optim.Adam([x], lr=lr)
        for _ in range(int(iterations)):
            acts = net.encode(x)
            style = _style_term(gram_matrix(acts), [t[None] for t in targets])
            content_term = torch.stack(
                [((a - c) ** 2).sum() / (c**2).sum().clamp_min(1e-12) for a, c in zip(acts, content_acts, strict=True)]
            ).mean()
            loss = style_weight * style + content_weight * content_term
            loss = loss + losses.weighted_sum(recon(x, content), weights)
            if history is not None:
                history.append(float(style.detach()))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
    finally:
        for p, r in zip(net.parameters(), requires, strict=True):
            p.requires_grad_(r)
        net.train(was_training)
    out = x.detach()[0].numpy().astype(np.float64)
    return out * np.asarray(std, np.float64) + np.asarray(mean, np.float64)
