"""Teach a trained model a new style from a few clips (``reslgan add-style``), every known style left as it was.

What is learnt, and why only this: G knows a style by two rows, its embedding (added to the transfer module's
input) and its posture prior (added to its output); D by one, its projection row. A new style gets one new row
of each, learnt here; every shared weight and every known style's rows are frozen and written back bit for bit,
so a known style's output cannot change (a test holds it), and a few clips cannot overfit millions of weights.

- G's posture row is the clips' mean pose offset from the model's neutral windows moving at the same speed
  (``reslgan.inference.posture``, as in training), and stays there by default (``posture_lr`` 0); its embedding and
  D's row are learnt, starting from the rows of the known style whose posture row points most nearly the way the clips'
  offset does (cosine; ``init="nearest"``, the default; ``"mean"``: the mean of the known styles' rows, and the
  fallback for a model without a posture prior). Why nearest: from the mean of the known rows, youthful added to
  the shared base without it (10 clips, draws 0 and 1) read pose-only youthful on 0.56 and 0.67 of the val
  walks; started from the nearest known style's rows, 0.89 and 0.89 (docs/results.md, "Tried and dropped").
  Why the posture row is fixed: learnt at the embedding's rate, the posture row drifted from the clips' offset
  (cosine 0.98 to the style's offset over all its train clips) to
  0.79-0.89 and grew by half; on the val split (3 clips, 3 draws, docs/results.md) a fixed row raised feminine's
  pose-only SRA from 0.11 / 0.89 / 1.00 to 1.00 / 1.00 / 1.00 and lowered youthful's from 0.89 ×3 to
  0.67 / 0.78 / 0.89: better on the mean and on the worse style. ``posture_lr`` > 0 learns it too.
- The real windows are the clips' windows, each neutral input paired with the clips' windows whose root moves
  most like it (``gan.pairing: speed``), and the neutral inputs are the model file's neutral windows of the clips'
  kind of motion (``--action``: walks and turns for a walk); a walk's offset from a neutral jump is not a style.
- G's loss: D's features (``Discriminator.features``, what it sees of the pose and of its changes), averaged over
  the batch and matched to those of the paired clip windows (each feature scaled by its spread over the clips),
  plus the model's content terms with the training config's weights, on the output a user gets
  (``gan.adversarial_on``). Not the adversarial term: on the val split, one new G row against a frozen D and one
  trained D row fooled that linear critic with motion the judges called neither the style nor the action (style
  and action recognised 0 %), while matching D's features kept the action and reached the style (see
  docs/results.md). D's new row is still trained as the new style's critic (WGAN-GP), for the score below and for
  the model file.
- The neutral inputs, D and its config come from the model file (``reslgan.inference.model_file.Adaptation``).
- The new rows are averaged over the last half of the steps (the saved model depends less on where it stopped).

The scores printed at the end are the model's own, since the project's judges know only the trained styles:
D's margin (its mean score of the clips' windows minus that of the outputs: how far apart D still tells them)
and the posture reached (the outputs' mean pose change from their inputs, projected on the clips' mean pose
offset: 1 = the clips' posture at the inputs' speed).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.func import functional_call
from tqdm import tqdm

from reslgan.data import features
from reslgan.data.features import N_POSE
from reslgan.data.windows import window_starts
from reslgan.inference.batch import collect_inputs
from reslgan.inference.model_file import Adaptation, ModelRecord, load_adaptable, save_model
from reslgan.inference.pace import action_group, style_paces
from reslgan.inference.posture import nearest_in_pool, root_descriptors, window_posture_offsets
from reslgan.mocap import retarget
from reslgan.train import ADD_STYLE_LR, ADD_STYLE_POSTURE_LR, ADD_STYLE_STEPS, losses
from reslgan.train.models import Discriminator, DiscriminatorConfig, refine_output, torch_networks, torch_threads

#: Windows of the new clips start every window / CLIP_HOPS frames (denser than the data stage: few clips).
CLIP_HOPS = 4


@dataclass
class StyleClips:
    """The new style's clips on the canonical skeleton, cut into windows of the model's length."""

    windows: np.ndarray  # (N, W, 66) unnormalised features
    files: list[dict]  # per clip used: file, sha256, frames, seconds
    skipped: list[str] = field(default_factory=list)  # why a clip gave no window

    @property
    def seconds(self) -> float:
        return float(sum(f["seconds"] for f in self.files))


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_style_clips(paths: Sequence[str | Path], fps: float, window: int,
                     skeleton: str | Path | dict = "auto") -> StyleClips:  # fmt: skip
    """BVH files and folders of ``paths`` retargeted as the data stage does, in ``window``-frame windows.

    A clip shorter than one window is skipped with a note; an unreadable one raises its ``FILE:LINE`` error;
    no window at all is a ValueError that says how much motion is needed.
    """
    files, bad = collect_inputs(list(paths))
    if bad:
        raise ValueError(bad[0][1])
    if not files:
        raise ValueError("add-style needs at least one BVH clip of the new style")
    chunks, used, skipped = [], [], []
    for path in files:
        positions = retarget.load_canonical(path, skeleton, fps).positions
        n = len(positions)
        starts = window_starts(n, window, max(1, window // CLIP_HOPS))
        if len(starts) == 0:
            skipped.append(f"{path}: {n} frames ({n / fps:.2f} s at {fps:g} fps), shorter than one window "
                           f"({window} frames = {window / fps:.2f} s): not used")  # fmt: skip
            continue
        feats = features.encode(positions, fps)
        chunks.append(feats[starts[:, None] + np.arange(window)[None, :]])
        used.append({"file": str(path), "sha256": _sha256(path), "frames": int(n), "seconds": n / fps})
    if not chunks:
        raise ValueError(f"add-style needs at least one clip of {window} frames ({window / fps:.2f} s at {fps:g} fps) "
                         f"or longer; got {len(files)} shorter clip(s): " + "; ".join(skipped))  # fmt: skip
    return StyleClips(np.concatenate(chunks).astype(np.float32), used, skipped)


@dataclass
class AddStyleResult:
    """What ``add_style`` wrote and measured."""

    path: Path
    style: str
    clips: StyleClips
    steps: int
    seconds: float
    margin_before: float  # D's mean score of the clips' windows minus the outputs' (new row), at the start
    margin_after: float
    posture_before: float  # share of the clips' mean pose offset the outputs reach (1 = all of it)
    posture_after: float
    init_from: tuple[str, ...] = ()  # the known styles whose rows the new ones started from

    def summary(self) -> str:
        return (f"{self.path}: style {self.style!r} added from {len(self.clips.files)} clip(s), "
                f"{self.clips.seconds:.1f} s of motion ({len(self.clips.windows)} windows), {self.steps} steps in "
                f"{self.seconds:.0f} s, starting from the rows of {' + '.join(self.init_from) or '?'}\n"
                f"  D's margin (clips minus outputs; 0 = D cannot tell them apart): {self.margin_before:.3f} at the "
                f"start, {self.margin_after:.3f} at the end\n"
                f"  posture reached (outputs' pose change over the clips' offset at the same speed; 1 = all): "
                f"{self.posture_before:.2f} at the start, {self.posture_after:.2f} at the end\n"
                "  (the model's own scores: the evaluation's judges know only the styles they were trained on)")


class _NewStyle(torch.nn.Module):
    """The model's G and D frozen, with one new row of G's embedding, G's posture prior and D's projection."""

    def __init__(self, record: ModelRecord, gen: dict, ref: dict, adaptation: Adaptation, index: int,
                 prior: np.ndarray, start: Sequence[int]) -> None:  # fmt: skip
        super().__init__()
        self.g, self.r = torch_networks(record, gen, ref)
        self.g.requires_grad_(False)
        self.r.requires_grad_(False)
        self.d = Discriminator(len(record.styles), DiscriminatorConfig(**record.discriminator_config)).eval()
        self.d.load_state_dict({k: torch.as_tensor(v) for k, v in adaptation.discriminator.items()})
        self.d.requires_grad_(False)
        self.index = index
        start = list(start)  # the known styles whose rows the new ones start from (their mean)
        g_emb, d_emb = self.g.style_embedding.weight, self.d.style_embedding.weight
        self.g_embedding = torch.nn.Parameter(g_emb[start].mean(0).clone())
        self.g_prior = torch.nn.Parameter(torch.as_tensor(prior, dtype=torch.float32).clone())
        self.d_row = torch.nn.Parameter(d_emb[start].mean(0).clone())
        cfg = record.config
        self.mode, self.sigma = record.refine_mode, record.smooth_sigma_frames
        self.keep_root = bool(record.generator_config.get("keep_root", False))
        self.on_output = cfg.get("gan", {}).get("adversarial_on", "raw") == "output"

    @staticmethod
    def _with_row(table: torch.Tensor, row: torch.Tensor, index: int) -> torch.Tensor:
        rows = list(table.unbind(0)) + ([] if index < len(table) else [row])
        if index < len(table):
            rows[index] = row
        return torch.stack(rows)

    def generate(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(G's motion, the output a user gets) of normalised windows ``x`` in the new style."""
        tables = {"style_embedding.weight": self._with_row(self.g.style_embedding.weight, self.g_embedding, self.index),
                  "posture_prior": self._with_row(self.g.posture_prior, self.g_prior, self.index)}  # fmt: skip
        style = torch.full((len(x),), self.index, dtype=torch.long)
        motion = functional_call(self.g, tables, (x, style))
        out = refine_output(self.mode, self.r, motion, x, self.sigma)
        if self.keep_root:
            out = torch.cat([out[..., :N_POSE], x[..., N_POSE:]], dim=-1)
        return motion, out

    def score(self, x: torch.Tensor) -> torch.Tensor:
        table = {"style_embedding.weight": self._with_row(self.d.style_embedding.weight, self.d_row, self.index)}
        return functional_call(self.d, table, (x, torch.full((len(x),), self.index, dtype=torch.long)))


def start_styles(prior_rows: np.ndarray, offset: np.ndarray, known: Sequence[int], init: str = "nearest") -> list[int]:
    """Which known styles' rows a new style's rows start from (module docstring): ``nearest``, the one whose posture
    row (``prior_rows``, G's table) has the highest cosine with the clips' pose ``offset``; ``mean``, all of them.
    ``nearest`` falls back to all when the known rows or the offset are zero (a model trained without a prior)."""
    if init not in ("nearest", "mean"):
        raise ValueError(f"init must be 'nearest' or 'mean', got {init!r}")
    known = list(known)
    rows = np.asarray(prior_rows, np.float64)[known, : len(offset)]
    norms = np.linalg.norm(rows, axis=1) * np.linalg.norm(offset)
    if init == "mean" or not (norms > 1e-12).any():
        return known
    cosine = np.where(norms > 1e-12, rows @ np.asarray(offset, np.float64) / np.maximum(norms, 1e-12), -np.inf)
    return [known[int(np.argmax(cosine))]]


def _posture_reached(out: torch.Tensor, x: torch.Tensor, offset: np.ndarray) -> float:
    change = (out[..., :N_POSE] - x[..., :N_POSE]).mean(dim=(0, 1)).detach().numpy().astype(np.float64)
    norm = float(offset @ offset)
    return float(change @ offset / norm) if norm > 0 else float("nan")


def add_style(
    model_path: str | Path, name: str, clips: Sequence[str | Path], out_path: str | Path, *,
    steps: int = ADD_STYLE_STEPS, seed: int = 0, lr: float = ADD_STYLE_LR, batch_size: int | None = None,
    posture_lr: float = ADD_STYLE_POSTURE_LR, skeleton: str | Path | dict = "auto",
    action: str = "walk", replace: bool = False, progress: bool = True, threads: int | None = None,
    init: str = "nearest",
) -> AddStyleResult:  # fmt: skip
    """Write ``out_path``: the model of ``model_path`` with style ``name`` learnt from ``clips`` (module docstring).

    ``posture_lr``: the learning rate of the new posture row (0: fixed at the clips' offset, the module docstring).
    ``action``: what the clips show (a walk's pace becomes the style's ``--pace style``); ``replace``: relearn a
    style the model already knows (its rows only); ``init``: where the new rows start (``start_styles``).
    Raises ValueError naming the file or the clip on bad input.
    """
    model_path, out_path = Path(model_path), Path(out_path)
    if steps < 1:
        raise ValueError(f"--steps must be >= 1, got {steps}")
    if not (lr > 0):
        raise ValueError(f"--lr must be > 0, got {lr}")
    if not (posture_lr >= 0):
        raise ValueError(f"--posture-lr must be >= 0, got {posture_lr}")
    name = str(name).strip()
    if not name or "/" in name:
        raise ValueError(f"--name must be a non-empty style name without '/', got {name!r}")
    record, gen, ref, adaptation = load_adaptable(model_path)
    if name == record.neutral:
        raise ValueError(f"{model_path}: {name!r} is the model's neutral (input) style; choose another name")
    if name in record.styles and not replace:
        raise ValueError(f"{model_path}: the model already knows style {name!r} (styles: {', '.join(record.styles)}); "
                         "choose another name or pass --replace to relearn it")  # fmt: skip
    window = int(adaptation.neutral.shape[1])
    style_clips = read_style_clips(clips, record.fps, window, skeleton)
    with torch_threads(threads):
        return _adapt(model_path, out_path, record, gen, ref, adaptation, name, style_clips, steps, seed, lr,
                      posture_lr, batch_size, action, progress, init)  # fmt: skip


def _adapt(model_path: Path, out_path: Path, record: ModelRecord, gen: dict, ref: dict, adaptation: Adaptation,
           name: str, style_clips: StyleClips, steps: int, seed: int, lr: float, posture_lr: float,
           batch_size: int | None, action: str, progress: bool, init: str) -> AddStyleResult:  # fmt: skip
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    rng = np.random.default_rng([seed, 15])
    gc = record.config.get("gan", {})
    mean, std = record.mean.astype(np.float32), record.std.astype(np.float32)
    kind_of = _same_kind(adaptation.actions.astype(str), action)
    neutral = adaptation.neutral[kind_of].astype(np.float32)
    contacts_n = adaptation.contacts[kind_of].astype(np.float32)
    real = ((style_clips.windows - mean) / std).astype(np.float32)
    raw_neutral = neutral * std + mean
    desc_n, desc_r = root_descriptors(raw_neutral), root_descriptors(style_clips.windows)
    k = int(gc.get("pairing_k", 16))
    mode = str(record.generator_config.get("posture_prior", "none"))
    offset = window_posture_offsets(  # the clips' offset (also for the score when the model has no prior)
        np.concatenate([neutral, real]), np.array(["n"] * len(neutral) + ["s"] * len(real)), "n", ["s"],
        "speed" if mode == "none" else mode, k, raw=np.concatenate([raw_neutral, style_clips.windows]))[0]
    keep_root = bool(record.generator_config.get("keep_root", False))
    prior = np.zeros(N_POSE if keep_root else features.N_FEATURES, np.float32)
    if mode != "none":
        prior[:N_POSE] = offset
    index = record.styles.index(name) if name in record.styles else len(record.styles)
    start = start_styles(gen["posture_prior"], offset, [i for i in range(len(record.styles)) if i != index], init)
    net = _NewStyle(record, gen, ref, adaptation, index, prior, start)
    init_from = tuple(record.styles[i] for i in start)
    candidates = nearest_in_pool(desc_n, desc_r, k)  # (Nn, k) clip windows paired with each neutral window
    x_all, c_all, r_all = torch.from_numpy(neutral), torch.from_numpy(contacts_n), torch.from_numpy(real)
    # the content terms' weights are the model's; the feature match has weight 1 (it stands where adversarial was)
    weights = {**{k_: float(v) for k_, v in gc.get("weights", {}).items()}, "feature_match": 1.0}
    recon = losses.ReconstructionLoss(mean, std, record.fps)
    kind = str(gc.get("adversarial", "wgan-gp"))
    gp_weight, drift = float(gc.get("gp_weight", 10.0)), float(gc.get("drift_weight", 1e-3))
    alpha = float(gc.get("rmsprop_alpha", 0.99))
    groups = [{"params": [net.g_embedding]}] + ([{"params": [net.g_prior], "lr": posture_lr}] if posture_lr > 0 else [])
    net.g_prior.requires_grad_(posture_lr > 0)
    opt_g = torch.optim.RMSprop(groups, lr=lr, alpha=alpha)
    opt_d = torch.optim.RMSprop([net.d_row], lr=lr, alpha=alpha)
    b = min(int(batch_size or gc.get("batch_size", 32)), len(neutral))
    probe = torch.from_numpy(neutral[rng.choice(len(neutral), min(64, len(neutral)), replace=False)])
    probe_real = r_all[torch.from_numpy(rng.choice(len(real), min(64, len(real)), replace=False))]

    def measure() -> tuple[float, float]:
        with torch.no_grad():
            _, out = net.generate(probe)
            margin = float(net.score(probe_real).mean() - net.score(out).mean())
            return margin, _posture_reached(out, probe, offset)

    with torch.no_grad():
        phi_scale = net.d.features(r_all).var(0) + 1e-6
    margin0, posture0 = measure()
    average: list[torch.Tensor] | None = None
    averaged = 0
    bar = tqdm(range(steps), desc=f"add-style {name}", unit="step", disable=not progress, dynamic_ncols=True,
               mininterval=1.0)  # fmt: skip
    for step in bar:
        idx = rng.choice(len(neutral), b, replace=False)
        picks = candidates[idx, rng.integers(candidates.shape[1], size=b)]
        x, contacts, r = x_all[idx], c_all[idx], r_all[torch.from_numpy(picks)]
        motion, out = net.generate(x)
        judged = out if net.on_output else motion
        fake = judged.detach()
        net.d_row.requires_grad_(True)
        s_real, s_fake = net.score(r), net.score(fake)
        d_loss = losses.d_adversarial(s_real, s_fake, kind)
        if kind == "wgan-gp":
            d_loss = d_loss + gp_weight * losses.gradient_penalty(net.score, r, fake) + drift * (s_real**2).mean()
        opt_d.zero_grad(set_to_none=True)
        d_loss.backward()
        opt_d.step()
        net.d_row.requires_grad_(False)
        # G: D's view of its outputs, matched on average to D's view of the paired clip windows (module docstring)
        phi_fake, phi_real = net.d.features(judged), net.d.features(r).detach()
        terms = {"feature_match": (((phi_fake.mean(0) - phi_real.mean(0)) ** 2) / phi_scale).mean()}
        terms.update(recon(judged, x, contacts))
        if weights.get("refine", 0.0) != 0.0:
            refined = net.r(motion) if net.mode == "none" else out
            terms["refine"] = losses.refinement_loss(refined, motion)
        g_loss = losses.weighted_sum(terms, weights)
        if not torch.isfinite(g_loss) or not torch.isfinite(d_loss):
            raise ValueError(f"add-style {name}: the loss became non-finite at step {step + 1}; try a smaller --lr")
        opt_g.zero_grad(set_to_none=True)
        g_loss.backward()
        opt_g.step()
        if step >= steps // 2:  # the average of the second half of the steps
            rows = [net.g_embedding.detach(), net.g_prior.detach(), net.d_row.detach()]
            averaged += 1
            average = [r_.clone() for r_ in rows] if average is None else [
                a + (r_ - a) / averaged for a, r_ in zip(average, rows, strict=True)]  # fmt: skip
        if (step + 1) % 10 == 0:
            bar.set_postfix(d=f"{d_loss.item():.3g}", match=f"{terms['feature_match'].item():.3g}", refresh=False)
    bar.close()
    with torch.no_grad():
        net.g_embedding.copy_(average[0])
        net.g_prior.copy_(average[1])
        net.d_row.copy_(average[2])
    margin1, posture1 = measure()
    seconds = time.perf_counter() - t0

    new_gen = {k_: np.array(v, copy=True) for k_, v in gen.items()}
    new_gen["style_embedding.weight"] = _put_row(gen["style_embedding.weight"], net.g_embedding, index)
    new_gen["posture_prior"] = _put_row(gen["posture_prior"], net.g_prior, index)
    new_d = {k_: np.array(v, copy=True) for k_, v in adaptation.discriminator.items()}
    new_d["style_embedding.weight"] = _put_row(adaptation.discriminator["style_embedding.weight"], net.d_row, index)
    styles = list(record.styles) if index < len(record.styles) else [*record.styles, name]
    pace_styles = np.array(["n"] * len(neutral) + [name] * len(real))
    pace_actions = np.concatenate([adaptation.actions[kind_of].astype(str), np.full(len(real), action)])
    pace = style_paces(np.concatenate([raw_neutral, style_clips.windows]), pace_styles, pace_actions, "n",
                       [name])[name]  # fmt: skip
    added = dict(record.extra.get("added_styles", {}))
    added[name] = {"clips": style_clips.files, "windows": int(len(real)), "steps": steps, "seed": seed, "lr": lr,
                   "posture_lr": posture_lr, "init": init, "init_from": list(init_from),
                   "batch_size": b, "action": action, "base_model": str(model_path),
                   "base_model_sha256": _sha256(model_path), "seconds": seconds, "margin": [margin0, margin1],
                   "posture_reached": [posture0, posture1]}  # fmt: skip
    new_record = ModelRecord(**{**{f: getattr(record, f) for f in record.__dataclass_fields__},
                                "styles": styles, "paces": {**record.paces, name: pace},
                                "extra": json.loads(json.dumps({**record.extra, "added_styles": added}))})  # fmt: skip
    save_model(out_path, new_record, new_gen, ref, Adaptation(new_d, adaptation.neutral, adaptation.contacts,
                                                              adaptation.actions))  # fmt: skip
    return AddStyleResult(out_path, name, style_clips, steps, seconds, margin0, margin1, posture0, posture1,
                          init_from)  # fmt: skip


def _same_kind(actions: np.ndarray, action: str) -> np.ndarray:
    """Which neutral windows show the clips' kind of motion (walks and turns, runs and dashes, else the same
    action; all when none does). Why: a style's posture is measured against neutral motion of the same kind, and a
    walk's offset from a neutral jump or a stretch is not a style."""
    group = action_group(action)
    keep = np.array([(action_group(a) == group) if group != "other" else a == action for a in actions], bool)
    return keep if keep.any() else np.ones(len(actions), bool)


def _put_row(table: np.ndarray, row: torch.Tensor, index: int) -> np.ndarray:
    """``table`` with row ``index`` set to ``row`` (appended when ``index`` is one past the end); the other rows
    are the original values, untouched."""
    value = row.detach().numpy().astype(table.dtype)
    if index == len(table):
        return np.concatenate([table, value[None]])
    out = np.array(table, copy=True)
    out[index] = value
    return out
