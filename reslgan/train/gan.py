"""Adversarial training of the generator G against the discriminator D, with R frozen.

Per step: G stylises a batch of neutral windows toward a random target style each; D takes
``d_steps`` updates on real windows of those styles versus G's (detached) outputs; then G takes one
update on adversarial + refinement + reconstruction losses (weights in config; the ``no_recon`` and
``no_refine`` variants zero theirs, and their terms are still computed without gradient and logged so
runs compare). RMSprop for both; G's learning rate is constant for ``decay_start_epoch`` epochs then
decays by ``lr_gamma`` per epoch. One epoch is one pass over the neutral train windows.
"""

from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch.optim.lr_scheduler import LRScheduler
from tqdm import tqdm

from reslgan import losses
from reslgan.models import Discriminator, DiscriminatorConfig, Generator, GeneratorConfig, load_refine, save_trained
from reslgan.train import VARIANTS, TrainingDivergedError, resolve_config, resolve_device, total_steps
from reslgan.train import checkpoint as ck
from reslgan.train.data import GanBatch, GanBatches, load_window_set, target_styles
from reslgan.train.refine import resume_or_clear, seed_everything, stats_fingerprint

LOG_FIELDS = (
    "step", "epoch", "d_loss", "d_adv", "gp", "w_dist", "g_loss", "g_adv", "refine", *losses.RECONSTRUCTION_TERMS,
    "lr_g", "lr_d", "seconds", "data_wait_s",
)  # fmt: skip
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


def variant_weights(weights: dict, variant: str) -> dict[str, float]:
    """Loss weights of a variant: ``no_recon`` zeroes every reconstruction term, ``no_refine`` the refinement."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose one of {', '.join(VARIANTS)}")
    w = {k: float(v) for k, v in weights.items()}
    if variant == "no_recon":
        w.update(dict.fromkeys(losses.RECONSTRUCTION_TERMS, 0.0))
    elif variant == "no_refine":
        w["refine"] = 0.0
    return w


def _file_hash(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _check_finite(step: int, epoch: int, what: str, total: torch.Tensor, parts: dict, ckpt_dir: Path | None) -> None:
    if torch.isfinite(total):
        return
    bad = ", ".join(f"{k}={v.item()}" for k, v in parts.items() if not torch.isfinite(v))
    last = ck.list_checkpoints(ckpt_dir) if ckpt_dir is not None else []
    raise TrainingDivergedError(
        f"GAN training: {what} loss is {total.item()} at step {step} (epoch {epoch})"
        f"{f' [{bad}]' if bad else ''}; stopped. Last good checkpoint: {last[-1] if last else 'none'}"
    )


class GanTrainer:
    """G, D, their optimisers and G's schedule, and one training step (shared with bench/train_step.py)."""

    def __init__(self, cfg: dict, n_styles: int, refine: torch.nn.Module, mean: np.ndarray, std: np.ndarray,
                 variant: str, device: torch.device) -> None:  # fmt: skip
        gc = cfg["gan"]
        self.weights = variant_weights(gc["weights"], variant)
        self.kind = gc["adversarial"]
        self.device = device
        self.gen_config = GeneratorConfig(**cfg["generator"])
        self.gen = Generator(n_styles, self.gen_config).to(device)
        self.disc = Discriminator(n_styles, DiscriminatorConfig(**cfg["discriminator"])).to(device)
        self.refine = refine.to(device).eval().requires_grad_(False)
        self.recon = losses.ReconstructionLoss(mean, std, float(cfg["fps"])).to(device)
        alpha = float(gc["rmsprop_alpha"])
        self.opt_g = torch.optim.RMSprop(self.gen.parameters(), lr=float(gc["lr_g"]), alpha=alpha)
        self.opt_d = torch.optim.RMSprop(self.disc.parameters(), lr=float(gc["lr_d"]), alpha=alpha)
        self.sched_g = DelayedExponentialLR(self.opt_g, int(gc["decay_start_epoch"]), float(gc["lr_gamma"]))
        self.gp_weight, self.drift_weight = float(gc["gp_weight"]), float(gc["drift_weight"])
        self.recon_on = any(self.weights[k] != 0.0 for k in losses.RECONSTRUCTION_TERMS)
        self.gen.train()
        self.disc.train()

    def state_dict(self) -> dict:
        return {"generator": self.gen.state_dict(), "discriminator": self.disc.state_dict(),
                "opt_g": self.opt_g.state_dict(), "opt_d": self.opt_d.state_dict(),
                "sched_g": self.sched_g.state_dict()}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.gen.load_state_dict(state["generator"])
        self.disc.load_state_dict(state["discriminator"])
        self.opt_g.load_state_dict(state["opt_g"])
        self.opt_d.load_state_dict(state["opt_d"])
        self.sched_g.load_state_dict(state["sched_g"])

    def step(self, b: GanBatch, step: int, ckpt_dir: Path | None = None) -> dict[str, float]:
        """``d_steps`` D updates then one G update on batch ``b``; returns the logged values."""
        while self.sched_g.last_epoch < b.epoch:
            self.sched_g.step()
        gen, disc, kind = self.gen, self.disc, self.kind
        motion = gen(b.neutral, b.style)
        fake = motion.detach()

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
            _check_finite(step, b.epoch, "discriminator", d_loss, {"d_adv": d_adv, "gp": gp}, ckpt_dir)
            self.opt_d.zero_grad(set_to_none=True)
            d_loss.backward()
            self.opt_d.step()
        disc.requires_grad_(False)

        terms = {"adversarial": losses.g_adversarial(disc(motion, b.style), kind)}
        if self.weights["refine"] != 0.0:
            terms["refine"] = losses.refinement_loss(self.refine(motion), motion)
        else:
            with torch.no_grad():
                terms["refine"] = losses.refinement_loss(self.refine(fake), fake)
        if self.recon_on:
            terms.update(self.recon(motion, b.neutral))
        else:
            with torch.no_grad():
                terms.update(self.recon(fake, b.neutral))
        g_loss = losses.weighted_sum(terms, self.weights)
        _check_finite(step, b.epoch, "generator", g_loss, terms, ckpt_dir)
        self.opt_g.zero_grad(set_to_none=True)
        g_loss.backward()
        self.opt_g.step()
        return {"d_loss": d_loss.item(), "d_adv": d_adv.item(), "gp": gp.item(),
                "w_dist": (s_real.mean() - s_fake.mean()).item(), "g_loss": g_loss.item(),
                "g_adv": terms["adversarial"].item(), **{k: terms[k].item() for k in terms if k != "adversarial"},
                "lr_g": self.opt_g.param_groups[0]["lr"], "lr_d": self.opt_d.param_groups[0]["lr"]}  # fmt: skip


def train_gan(
    index_path: Path, stats_path: Path, refine_path: Path, out_path: Path, log_path: Path, curve_path: Path,
    cfg: dict, variant: str, seed: int, device: str = "auto", threads: int | None = None,
) -> Path:  # fmt: skip
    """Train G (and D) for ``variant``; write the GAN model file, CSV log and curve. Returns ``out_path``."""
    cfg = resolve_config(cfg)
    gc = cfg["gan"]
    variant_weights(gc["weights"], variant)  # an unknown variant fails before any data is read
    kind = gc["adversarial"]
    dev = resolve_device(device, threads)
    out_path = Path(out_path)
    seed_everything(seed)

    train = load_window_set(index_path, stats_path, "train", dev)
    trained_refine = load_refine(refine_path)
    if not (np.allclose(trained_refine.mean, train.mean) and np.allclose(trained_refine.std, train.std)):
        raise ValueError(f"{refine_path}: the refine net was trained with other normalisation stats than "
                         f"{stats_path}; retrain it on these shards")  # fmt: skip
    neutral = str(gc["neutral_style"])
    targets, counts = target_styles(train.styles, neutral, int(gc["min_windows_per_style"]))
    if not targets:
        raise ValueError(f"{index_path}: no target style has >= {gc['min_windows_per_style']} train windows "
                         f"besides {neutral!r} (train windows per style: {counts})")  # fmt: skip
    batches = GanBatches(train, neutral, targets, int(gc["batch_size"]), int(gc["d_steps"]), seed)
    n_steps = total_steps(gc, batches.steps_per_epoch)

    trainer = GanTrainer(cfg, len(targets), trained_refine.refine, train.mean, train.std, variant, dev)

    ckpt_dir = ck.checkpoint_dir(out_path)
    identity = {"kind": "gan", "config": cfg, "seed": seed, "variant": variant, "refine": _file_hash(refine_path),
                "data": stats_fingerprint(train.mean, train.std, train.n, train.window)}  # fmt: skip
    start = 0
    found = resume_or_clear(ckpt_dir, identity)
    if found is not None:
        state, _ = found
        trainer.load_state_dict(state)
        ck.set_rng_state(state["rng"])
        start = int(state["step"])
    tqdm.write(f"[reslgan] GAN training ({variant}, {kind}) on {dev} ({torch.get_num_threads()} CPU threads): "
               f"{len(batches.neutral_idx)} neutral windows, "
               f"targets {targets}, {n_steps} steps, {batches.steps_per_epoch}/epoch"
               f"{f', resuming at step {start}' if start else ''}", file=sys.stderr)  # fmt: skip
    sidecar = {**identity, "styles": targets, "neutral": neutral, "style_counts": counts,
               "stats_path": str(stats_path), "mean": train.mean, "std": train.std, "device": str(dev)}  # fmt: skip

    log = ck.CsvLog(ckpt_dir / "log.csv", LOG_FIELDS)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    log.start(start)
    bar = tqdm(total=n_steps, initial=start, desc=f"gan[{variant}]", dynamic_ncols=True, mininterval=1.0,
               file=sys.stderr)  # fmt: skip
    every, keep = int(gc["checkpoint_every"]), int(gc["keep_checkpoints"])
    try:
        for step in range(start, n_steps):
            done = step + 1
            t0 = time.perf_counter()
            b = batches.batch(step)
            t1 = time.perf_counter()
            values = trainer.step(b, done, ckpt_dir)
            if dev.type == "cuda":
                torch.cuda.synchronize()
            row = {"step": done, "epoch": b.epoch, **values, "seconds": time.perf_counter() - t0,
                   "data_wait_s": t1 - t0}  # fmt: skip
            log.write(row)
            bar.update(1)
            if done % 10 == 0:
                bar.set_postfix(d=f"{row['d_loss']:.3f}", g=f"{row['g_adv']:.3f}", ref=f"{row['refine']:.3f}",
                                bone=f"{row['bone_length']:.2e}")  # fmt: skip
            if done % every == 0 or done == n_steps:
                log.flush()
                state = {**trainer.state_dict(), "rng": ck.rng_state()}
                ck.save_checkpoint(ckpt_dir, done, state, sidecar, keep)
    finally:
        bar.close()
        log.close()

    stz = cfg["stylize"]
    window = int(stz["refine_window"] or trained_refine.window)
    meta = {
        "styles": targets, "neutral": neutral, "mean": train.mean.tolist(), "std": train.std.tolist(),
        "generator_config": trainer.gen_config.to_dict(), "refine_config": trainer.refine.config.to_dict(),
        "discriminator_config": trainer.disc.config.to_dict(), "variant": variant, "fps": float(cfg["fps"]),
        "refine_window": window, "refine_hop": int(stz["refine_hop"] or max(1, window // 2)), "config": cfg,
        "seed": seed, "steps": n_steps, "device": str(dev), "stats_path": str(stats_path),
        "refine_path": str(refine_path), "style_counts": counts,
    }  # fmt: skip
    save_trained(out_path, trainer.gen.cpu().eval(), trainer.refine.cpu(), ck.json_roundtrip(meta))
    log.publish(Path(log_path))
    ck.plot_curves(Path(log_path), Path(curve_path), CURVE_COLUMNS, f"Res-LGAN {variant} ({kind}, {dev})")
    return out_path
