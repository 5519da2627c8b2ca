"""Adversarial training of the generator G against the discriminator D, with R frozen.

Per step: G stylises a batch of neutral windows toward a random target style each; D takes
``d_steps`` updates on real windows of those styles (drawn as ``gan.pairing`` says) versus G's
(detached) output; then G takes one update on adversarial + refinement + reconstruction losses
(weights in config; a variant, ``reslgan/common/presets/variants.yaml``, overrides some of them, and a term
with weight 0 is still computed without gradient and logged so runs compare). RMSprop for both; G's
learning rate is constant for ``decay_start_epoch`` epochs then decays by ``lr_gamma`` per epoch. One
epoch is one pass over the neutral train windows. With ``gan.select_every`` the run also keeps its model every so
many steps (``snapshot_steps``); which one is published is the evaluation layer's choice
(``reslgan.evaluate.snapshots``).

What D judges and the losses act on (``gan.adversarial_on``): ``raw`` is G's output M (the paper);
``output`` is the motion a user gets, ``refine_output(inference.refine_mode, R, M, I, sigma)`` with the root
channels the input's when ``generator.keep_root``: a style that R would smooth away, or that only shows in
M, does not count.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
import torch
from torch.optim.lr_scheduler import LRScheduler

from reslgan.data.features import N_POSE
from reslgan.inference.pace import WALK_ACTIONS, style_paces
from reslgan.inference.posture import performer_offsets, window_posture_offsets
from reslgan.train import checkpoint as ck
from reslgan.train import losses, resolve_config, total_steps
from reslgan.train.data import GanBatch, GanBatches, load_window_set, target_styles
from reslgan.train.loop import Run, check_finite, file_hash, publish, run_loop, seed_everything, stats_fingerprint
from reslgan.train.models import (
    Discriminator,
    DiscriminatorConfig,
    Generator,
    GeneratorConfig,
    load_refine,
    refine_output,
    resolve_device,
    save_trained,
    torch_threads,
)

LOG_FIELDS = (
    "epoch", "d_loss", "d_adv", "gp", "w_dist", "g_loss", "g_adv", "refine", *losses.RECONSTRUCTION_TERMS, "posture",
    "lr_g", "lr_d",
)  # fmt: skip
#: gan.input_posture_jitter leaves out clips whose own posture sits farther than this per joint (mean, metres)
#: from the other clips' at the same speed (the shared data: one CMU take at 24 cm; the next 6.3 cm, most 1.5)
MAX_PERFORMER_OFFSET_M = 0.10
CURVE_COLUMNS = ("d_loss", "w_dist", "gp", "g_adv", "refine", *losses.RECONSTRUCTION_TERMS)


class DelayedExponentialLR(LRScheduler):
    """Constant for the first ``decay_start`` epochs, then ``lr * gamma ** (epoch - decay_start + 1)``."""

    def __init__(self, optimizer: torch.optim.Optimizer, decay_start: int, gamma: float, last_epoch: int = -1):
        self.decay_start = int(decay_start)
        self.gamma = float(gamma)
        super().__init__(optimizer, last_epoch)

    def get_lr(self) -> list[float]:
        k = max(0, self.last_epoch - self.decay_start + 1)
        return [base * self.gamma**k for base in self.base_lrs]


class GanTrainer:
    """G, D, their optimisers and G's schedule, and one training step (shared with bench/train_step.py).

    ``cfg`` is a resolved training config (``resolve_config(cfg, variant)``).
    """

    def __init__(self, cfg: dict, n_styles: int, refine: torch.nn.Module, mean: np.ndarray, std: np.ndarray,
                 device: torch.device) -> None:  # fmt: skip
        gc = cfg["gan"]
        self.weights = {k: float(v) for k, v in gc["weights"].items()}
        self.kind = gc["adversarial"]
        self.device = device
        self.gen_config = GeneratorConfig(**cfg["generator"])
        self.gen = Generator(n_styles, self.gen_config).to(device)
        self.disc = Discriminator(n_styles, DiscriminatorConfig(**cfg["discriminator"])).to(device)
        self.refine = refine.to(device).eval().requires_grad_(False)
        self.refine_mode = str(cfg["inference"]["refine_mode"])
        self.smooth_sigma = float(cfg["inference"]["smooth_sigma_frames"])
        self.on_output = gc["adversarial_on"] == "output"
        self.recon = losses.ReconstructionLoss(mean, std, float(cfg["fps"])).to(device)
        alpha = float(gc["rmsprop_alpha"])
        self.opt_g = torch.optim.RMSprop(self.gen.parameters(), lr=float(gc["lr_g"]), alpha=alpha)
        self.opt_d = torch.optim.RMSprop(self.disc.parameters(), lr=float(gc["lr_d"]), alpha=alpha)
        self.sched_g = DelayedExponentialLR(self.opt_g, int(gc["decay_start_epoch"]), float(gc["lr_gamma"]))
        self.gp_weight, self.drift_weight = float(gc["gp_weight"]), float(gc["drift_weight"])
        self.recon_on = any(self.weights[k] != 0.0 for k in losses.RECONSTRUCTION_TERMS)
        # G's weights averaged over steps (0: off): a GAN's last step is one point of an oscillation, the average
        # is the centre it oscillates around, so the saved model depends less on where the run stopped.
        self.ema_decay = float(gc["ema_decay"])
        self.ema = copy.deepcopy(self.gen).eval().requires_grad_(False) if self.ema_decay > 0 else None
        self.gen.train()
        self.disc.train()

    def set_posture_prior(self, prior: np.ndarray) -> None:
        """The generator's (and its average's) posture prior (n_styles, n_out), normalised units."""
        value = torch.as_tensor(np.asarray(prior, np.float32), device=self.device)
        for g in (self.gen, self.ema):
            if g is not None:
                g.posture_prior.copy_(value)

    @property
    def published(self) -> Generator:
        """The generator a model file holds: the weight average when ``ema_decay`` > 0, else G itself."""
        return self.gen if self.ema is None else self.ema

    @torch.no_grad()
    def _update_ema(self) -> None:
        if self.ema is None:
            return
        for avg, p in zip(self.ema.parameters(), self.gen.parameters(), strict=True):
            avg.lerp_(p, 1.0 - self.ema_decay)

    def state_dict(self) -> dict:
        state = {"generator": self.gen.state_dict(), "discriminator": self.disc.state_dict(),
                 "opt_g": self.opt_g.state_dict(), "opt_d": self.opt_d.state_dict(),
                 "sched_g": self.sched_g.state_dict()}  # fmt: skip
        if self.ema is not None:
            state["ema"] = self.ema.state_dict()
        return state

    def load_state_dict(self, state: dict) -> None:
        if self.ema is not None:
            self.ema.load_state_dict(state["ema"])
        self.gen.load_state_dict(state["generator"])
        self.disc.load_state_dict(state["discriminator"])
        self.opt_g.load_state_dict(state["opt_g"])
        self.opt_d.load_state_dict(state["opt_d"])
        self.sched_g.load_state_dict(state["sched_g"])

    def output(self, motion: torch.Tensor, neutral: torch.Tensor) -> torch.Tensor:
        """The motion a user gets from G's ``motion`` (see the module docstring): the one output stage
        (``inference.output.combine`` via ``refine_output``), the root the input's when G keeps it."""
        out = refine_output(self.refine_mode, self.refine, motion, neutral, self.smooth_sigma)
        if self.gen_config.keep_root:  # normalised units here; inference restores the raw float64 root too
            out = torch.cat([out[..., :N_POSE], neutral[..., N_POSE:]], dim=-1)
        return out

    def step(self, b: GanBatch) -> dict[str, float]:
        """``d_steps`` D updates then one G update on batch ``b``; returns the logged values."""
        while self.sched_g.last_epoch < b.epoch:
            self.sched_g.step()
        gen, disc, kind = self.gen, self.disc, self.kind
        # G's input: the neutral window, in another performer's posture when gan.input_posture_jitter is on; the
        # content terms below keep to the window itself (the shift is constant, so only foot heights differ)
        given = b.neutral
        if b.posture_shift is not None:
            given = torch.cat([b.neutral[..., :N_POSE] + b.posture_shift[:, None, :], b.neutral[..., N_POSE:]], -1)
        motion = gen(given, b.style)
        out = self.output(motion, given)
        judged = out if self.on_output else motion
        fake = judged.detach()

        disc.requires_grad_(True)
        for real in b.real:
            s_real, s_fake = disc(real, b.style), disc(fake, b.style)
            d_adv = losses.d_adversarial(s_real, s_fake, kind)
            if kind == "wgan-gp":
                gp = losses.gradient_penalty(lambda z: disc(z, b.style), real, fake)  # noqa: B023
                d_loss = d_adv + self.gp_weight * gp + self.drift_weight * (s_real**2).mean()
            else:
                gp = torch.zeros((), device=self.device)
                d_loss = d_adv
            check_finite("discriminator", d_loss, {"d_adv": d_adv, "gp": gp})
            self.opt_d.zero_grad(set_to_none=True)
            d_loss.backward()
            self.opt_d.step()
        disc.requires_grad_(False)

        terms = {"adversarial": losses.g_adversarial(disc(judged, b.style), kind)}
        # Refinement: how far M is from the motion R makes of it (|R(M) - M|^2 in the paper's full mode).
        refined = self.refine(motion) if self.refine_mode == "none" else out
        if self.weights["refine"] != 0.0:
            terms["refine"] = losses.refinement_loss(refined, motion)
        else:
            with torch.no_grad():
                terms["refine"] = losses.refinement_loss(refined, motion)
        if self.recon_on:
            terms.update(self.recon(judged, b.neutral, b.contacts))
        else:
            with torch.no_grad():
                terms.update(self.recon(fake, b.neutral, b.contacts))
        scale = self.recon.std[:N_POSE]  # normalised pose -> metres (the mean cancels in a change)
        with torch.set_grad_enabled(self.weights.get("posture", 0.0) != 0.0):
            terms["posture"] = losses.posture_loss(judged[..., :N_POSE] * scale, given[..., :N_POSE] * scale,
                                                   gen.posture_prior[b.style] * scale)  # fmt: skip
        g_loss = losses.weighted_sum(terms, self.weights)
        check_finite("generator", g_loss, terms)
        self.opt_g.zero_grad(set_to_none=True)
        g_loss.backward()
        self.opt_g.step()
        self._update_ema()
        return {"d_loss": d_loss.item(), "d_adv": d_adv.item(), "gp": gp.item(),
                "w_dist": (s_real.mean() - s_fake.mean()).item(), "g_loss": g_loss.item(),
                "g_adv": terms["adversarial"].item(), **{k: terms[k].item() for k in terms if k != "adversarial"},
                "lr_g": self.opt_g.param_groups[0]["lr"], "lr_d": self.opt_d.param_groups[0]["lr"]}  # fmt: skip


def snapshot_steps(n_steps: int, every: int, start_share: float) -> list[int]:
    """The steps whose model a run keeps for the selection: every ``every`` steps from ``start_share`` of the run
    on, and the last step (none when ``every`` is 0: the last step is published as it is)."""
    if every <= 0:
        return []
    first = start_share * n_steps
    return [k for k in range(every, n_steps, every) if k >= first] + [n_steps]


def adaptation_sample(neutral_idx: np.ndarray, n: int, seed: int) -> np.ndarray:
    """The neutral train windows a model file keeps for add-style: ``n`` of them, a pure function of the seed."""
    rng = np.random.default_rng([seed, 14])
    return np.sort(rng.choice(neutral_idx, min(n, len(neutral_idx)), replace=False))


def train_gan(
    index_path: Path, stats_path: Path, refine_path: Path, out_path: Path, log_path: Path, curve_path: Path,
    cfg: dict, variant: str, seed: int, device: str = "auto", threads: int | None = None,
) -> Path:  # fmt: skip
    """Train G (and D) for ``variant``; write the GAN model file, CSV log and curve. Returns ``out_path``.

    ``threads``: torch CPU threads for the run (the Snakemake rule's ``threads``; None keeps torch's setting).
    """
    resolved = resolve_config(cfg, variant)  # an unknown variant or key fails before any data is read
    with torch_threads(threads):
        return _train(Path(index_path), Path(stats_path), Path(refine_path), Path(out_path), Path(log_path),
                      Path(curve_path), resolved, variant, seed, resolve_device(device))  # fmt: skip


def _train(index_path: Path, stats_path: Path, refine_path: Path, out_path: Path, log_path: Path, curve_path: Path,
           cfg: dict, variant: str, seed: int, dev: torch.device) -> Path:  # fmt: skip
    gc = cfg["gan"]
    seed_everything(seed)
    train = load_window_set(index_path, stats_path, "train", dev, list(gc["exclude_styles"]))
    trained_refine = load_refine(refine_path)
    if not (np.allclose(trained_refine.mean, train.mean) and np.allclose(trained_refine.std, train.std)):
        raise ValueError(f"{refine_path}: the refine net was trained with other normalisation stats than "
                         f"{stats_path}; retrain it on these shards")  # fmt: skip
    neutral = str(gc["neutral_style"])
    targets, counts = target_styles(train.styles, neutral, int(gc["min_windows_per_style"]))
    if not targets:
        raise ValueError(f"{index_path}: no target style has >= {gc['min_windows_per_style']} train windows "
                         f"besides {neutral!r} (train windows per style: {counts})")  # fmt: skip
    normalised = train.windows.cpu().numpy()
    raw = normalised * train.std + train.mean  # the root descriptors and the paces are in physical units
    jitter = float(gc["input_posture_jitter"])
    performers = None
    if jitter > 0:  # the neutral walks' and turns' performer offsets, in normalised units
        use = (train.styles == neutral) & np.isin(train.actions, WALK_ACTIONS)
        performers = performer_offsets(normalised[use], train.clips[use], int(gc["pairing_k"]), raw=raw[use])
        size = np.linalg.norm((performers * train.std[:N_POSE]).reshape(len(performers), -1, 3), axis=-1).mean(1)
        performers = performers[size <= MAX_PERFORMER_OFFSET_M]  # farther is an odd take, not a way of walking
    batches = GanBatches(train, neutral, targets, int(gc["batch_size"]), int(gc["d_steps"]), seed,
                         pairing=str(gc["pairing"]), pairing_k=int(gc["pairing_k"]), performers=performers,
                         jitter=jitter)  # fmt: skip
    n_steps = total_steps(gc, batches.steps_per_epoch)
    trainer = GanTrainer(cfg, len(targets), trained_refine.refine, train.mean, train.std, dev)
    prior = window_posture_offsets(normalised, train.styles, neutral, targets, trainer.gen_config.posture_prior,
                                   int(gc["pairing_k"]), raw=raw,
                                   actions=train.actions if gc["posture_from"] == "walks" else None)  # fmt: skip
    if trainer.gen.n_out != prior.shape[1]:  # G predicts the root too (keep_root off): no prior on the root
        prior = np.concatenate([prior, np.zeros((len(targets), trainer.gen.n_out - prior.shape[1]))], axis=1)
    trainer.set_posture_prior(prior)
    paces = style_paces(raw, train.styles, train.actions, neutral, targets)

    stz = cfg["inference"]
    window = int(stz["refine_window"] or trained_refine.window)
    candidates = snapshot_steps(n_steps, int(gc["select_every"]), float(gc["select_from"]))
    meta = {
        "styles": targets, "neutral": neutral, "mean": train.mean.tolist(), "std": train.std.tolist(),
        "generator_config": trainer.gen_config.to_dict(), "refine_config": trainer.refine.config.to_dict(),
        "discriminator_config": trainer.disc.config.to_dict(), "variant": variant, "fps": float(cfg["fps"]),
        "excluded_styles": list(gc["exclude_styles"]),
        "refine_window": window, "refine_hop": int(stz["refine_hop"] or max(1, window // 2)),
        "refine_mode": trainer.refine_mode, "smooth_sigma_frames": trainer.smooth_sigma, "config": cfg, "seed": seed,
        "paces": paces,
        "steps": n_steps, "device": str(dev),
        "stats_path": str(stats_path), "refine_path": str(refine_path), "style_counts": counts,
        "snapshot_steps": candidates,
    }  # fmt: skip
    keep = adaptation_sample(batches.neutral_idx, int(gc["adaptation_windows"]), seed)
    contacts = train.contacts[keep].cpu().numpy()

    def save(path: Path, at_step: int) -> None:
        save_trained(path, trainer.published, trainer.refine, ck.json_roundtrip({**meta, "snapshot_step": at_step}),
                     trainer.disc, normalised[keep], contacts, train.actions[keep])  # fmt: skip

    def step(k: int) -> dict:
        t0 = time.perf_counter()
        b = batches.batch(k)
        wait = time.perf_counter() - t0
        values = {"epoch": b.epoch, **trainer.step(b), "data_wait_s": wait}
        if k + 1 in candidates:  # the model as it is now, an ordinary model file the selection may publish
            save(ck.snapshot_path(ck.checkpoint_dir(out_path), k + 1), k + 1)
        return values

    identity = {"kind": "gan", "config": cfg, "seed": seed, "variant": variant, "refine": file_hash(refine_path),
                "data": stats_fingerprint(train.mean, train.std, train.n, train.window)}  # fmt: skip
    run = Run(
        name=f"gan[{variant}]", out_path=out_path, n_steps=n_steps, steps_per_epoch=batches.steps_per_epoch,
        step=step, state=trainer.state_dict, load_state=trainer.load_state_dict, identity=identity,
        sidecar={**identity, "styles": targets, "neutral": neutral, "style_counts": counts,
                 "stats_path": str(stats_path), "mean": train.mean, "std": train.std, "device": str(dev)},
        log_fields=LOG_FIELDS, checkpoint_every=int(gc["checkpoint_every"]),
        keep_checkpoints=int(gc["keep_checkpoints"]),
        describe=f"{gc['adversarial']} on {dev}, {len(batches.neutral_idx)} neutral windows, targets {targets}, "
                 f"{batches.steps_per_epoch} steps/epoch",
        postfix=("d_loss", "g_adv", "refine", "foot_contact"), cuda=dev.type == "cuda",
    )  # fmt: skip
    run_loop(run)
    save(out_path, n_steps)
    publish(run, log_path, curve_path, CURVE_COLUMNS, f"Res-LGAN {variant} ({gc['adversarial']}, {dev})")
    return out_path
