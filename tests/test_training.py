"""Training: refine pretraining and GAN training learn, resume bit-identically after SIGKILL, stop on NaN.

The data is a tiny procedural dataset written through the real clip store and shard writer: walks on
the canonical skeleton in three clearly separable styles (tired: spine, chest and neck pitched
forward, head ~5 cm lower; zombie: both arms held straight forward, hands ~0.4 m further forward).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from reslgan.common.plots import read_log
from reslgan.data import features
from reslgan.data.clips import Clip, write_store
from reslgan.data.shards import load_windows, write_shards
from reslgan.inference import nets
from reslgan.mocap.kinematics import forward_kinematics
from reslgan.mocap.skeleton import CANONICAL
from reslgan.train import PRESET_NAMES, TrainingDivergedError, losses, resolve_config, variant_names
from reslgan.train.checkpoint import checkpoint_dir, list_checkpoints
from reslgan.train.gan import LOG_FIELDS, train_gan
from reslgan.train.models import Generator, GeneratorConfig, load_refine, load_trained, resolve_device
from reslgan.train.refine import pretrain_refine

FPS = 30.0
J = {n: i for i, n in enumerate(CANONICAL.names)}
HEAD_Y = 3 * J["Head"] + 1
HAND_Z = [3 * J["LeftHand"] + 2, 3 * J["RightHand"] + 2]
BASE = {"preset": "ci", "fps": FPS}


def walk_positions(style: str, rng: np.random.Generator, n_frames: int) -> np.ndarray:
    """World positions (T, 21, 3) of a procedural walk in ``style`` (exact canonical bone lengths)."""
    t = np.arange(n_frames) / FPS
    phase = 2 * np.pi * rng.uniform(0.8, 1.2) * t + rng.uniform(0, 2 * np.pi)
    heading = rng.uniform(-np.pi, np.pi) + rng.uniform(-0.3, 0.3) * t
    s = np.sin(phase)
    rot = np.zeros((n_frames, 21, 3))  # local rotation vectors
    rot[:, J["LeftUpLeg"], 0], rot[:, J["RightUpLeg"], 0] = -0.45 * s, 0.45 * s
    rot[:, J["LeftLeg"], 0] = 0.5 * np.maximum(0, np.sin(phase + 1.2))
    rot[:, J["RightLeg"], 0] = 0.5 * np.maximum(0, -np.sin(phase + 1.2))
    rot[:, J["LeftArm"]], rot[:, J["RightArm"]] = [0, 0, -1.3], [0, 0, 1.3]  # arms hang down
    rot[:, J["LeftArm"], 1] = rot[:, J["RightArm"], 1] = 0.3 * s
    if style == "tired":
        rot[:, J["Spine"], 0], rot[:, J["Spine1"], 0], rot[:, J["Neck1"], 0] = 0.35, 0.17, 0.26
    elif style == "zombie":
        rot[:, J["LeftArm"]], rot[:, J["RightArm"]] = [0, -np.pi / 2, 0], [0, np.pi / 2, 0]
    rot[:, 0, 1] = heading
    quats = Rotation.from_rotvec(rot.reshape(-1, 3)).as_quat().reshape(n_frames, 21, 4)
    trans = np.broadcast_to(CANONICAL.offsets, (n_frames, 21, 3)).copy()
    speed = rng.uniform(1.0, 1.4)
    root = np.cumsum(speed / FPS * np.stack([np.sin(heading), np.zeros(n_frames), np.cos(heading)], -1), axis=0)
    root[:, 1] = 0.92 + 0.02 * np.sin(2 * phase)
    trans[:, 0] = root
    return forward_kinematics(CANONICAL, quats, trans)[0]


def make_shards(out_dir: Path, clips_per_style: int = 8, n_frames: int = 96, window: int = 32) -> Path:
    rng = np.random.default_rng(0)
    clips = []
    for style in ("neutral", "tired", "zombie"):
        for k in range(clips_per_style):
            p = walk_positions(style, rng, n_frames)
            labels = {"source": f"{style}_{k}.bvh", "subject": f"s{k % 3}", "action": "walk", "style": style,
                      "family": "synthetic"}  # fmt: skip
            clips.append(Clip(f"{style}_{k:02d}", features.encode(p, FPS), p, features.foot_contacts(p, FPS),
                              features.root_start(p, FPS), FPS, labels))  # fmt: skip
    write_store(clips, out_dir / "store.h5")
    write_shards([out_dir / "store.h5"], out_dir / "shards", window=window, stride=window // 2, seed=0)
    return out_dir / "shards"


pytestmark = pytest.mark.usefixtures("torch_one_thread")


@pytest.fixture(scope="module")
def shards(tmp_path_factory) -> Path:
    return make_shards(tmp_path_factory.mktemp("data"))


@pytest.fixture(scope="module")
def refined(shards, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("refine")
    cfg = {**BASE, "refine": {"max_steps": 120, "epochs": 1000, "batch_size": 16, "val_every": 40}}
    return pretrain_refine(shards / "index.parquet", shards / "stats.npz", out / "refine.pt", out / "refine.csv",
                           out / "refine.png", cfg, seed=3, device="cpu")  # fmt: skip


GAN_CFG = {**BASE, "gan": {"max_steps": 200, "epochs": 10000, "batch_size": 16, "checkpoint_every": 100}}


@pytest.fixture(scope="module")
def gan_full(shards, refined, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("gan")
    return train_gan(shards / "index.parquet", shards / "stats.npz", refined, out / "gan.npz", out / "gan.csv",
                     out / "gan.png", GAN_CFG, "full", seed=5, device="cpu")  # fmt: skip


def test_refine_pretraining_reduces_reconstruction_error(shards, refined) -> None:
    log = read_log(refined.with_suffix(".csv"))
    assert list(log) == ["step", "epoch", "loss", "val_loss", "lr", "seconds", "data_wait_s"]
    assert log["step"].tolist() == list(range(1, 121))
    val = log["val_loss"][np.isfinite(log["val_loss"])]
    assert len(val) == 3 and val[-1] < val[0]
    assert log["loss"][-10:].mean() < 0.35 * log["loss"][:5].mean()
    assert refined.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"

    trained = load_refine(refined)
    assert trained.window == 32 and trained.fps == FPS and trained.styles == ["neutral", "tired", "zombie"]
    windows, _ = load_windows(shards / "index.parquet", "val")
    x = torch.from_numpy((windows - trained.mean) / trained.std)
    torch.manual_seed(3)
    untrained = type(trained.refine)(trained.refine.config).eval()
    with torch.no_grad():
        err_trained = torch.mean((trained.refine(x) - x) ** 2).item()
        err_untrained = torch.mean((untrained(x) - x) ** 2).item()
    assert err_trained < 0.3 * err_untrained


def test_gan_moves_outputs_toward_target_styles(shards, refined, gan_full) -> None:
    windows, cols = load_windows(shards / "index.parquet", "train")
    neutral = windows[cols["style"] == "neutral"]
    model = load_trained(gan_full)
    assert model.styles == ["tired", "zombie"] and model.neutral == "neutral" and model.variant == "full"

    untrained = load_trained(gan_full)
    torch.manual_seed(5)
    fresh = Generator(2, GeneratorConfig(**model.record.generator_config)).eval()
    untrained.generator = nets.Generator({k: v.numpy() for k, v in fresh.state_dict().items()},
                                         fresh.config.transfer_layers)  # fmt: skip

    def measure(m, style: str) -> tuple[float, float]:
        out = np.stack([m.stylize(w, style) for w in neutral])
        return float(out[..., HEAD_Y].mean()), float(out[..., HAND_Z].mean())

    target = {s: (float(windows[cols["style"] == s][..., HEAD_Y].mean()),
                  float(windows[cols["style"] == s][..., HAND_Z].mean())) for s in ("tired", "zombie")}  # fmt: skip
    # tired: the head comes down (neutral ~1.339 m, tired ~1.288 m); zombie: the hands go forward (~ -0.03 -> 0.40 m)
    gap_trained = abs(measure(model, "tired")[0] - target["tired"][0])
    gap_untrained = abs(measure(untrained, "tired")[0] - target["tired"][0])
    print(f"tired head-height gap {gap_trained:.4f} m trained vs {gap_untrained:.4f} m untrained")
    assert gap_trained < 0.3 * gap_untrained, (gap_trained, gap_untrained)
    gap_trained = abs(measure(model, "zombie")[1] - target["zombie"][1])
    gap_untrained = abs(measure(untrained, "zombie")[1] - target["zombie"][1])
    print(f"zombie hand-forward gap {gap_trained:.4f} m trained vs {gap_untrained:.4f} m untrained")
    assert gap_trained < 0.3 * gap_untrained, (gap_trained, gap_untrained)


def test_gan_log_curve_checkpoints_and_files_load_weights_only(refined, gan_full) -> None:
    log = read_log(gan_full.with_suffix(".csv"))
    assert list(log) == ["step", *LOG_FIELDS, "seconds", "data_wait_s"]
    assert log["step"].tolist() == list(range(1, 201)) and np.isfinite(log["g_loss"]).all()
    assert (log["data_wait_s"] < log["seconds"]).all()
    assert gan_full.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    # ci preset: G's lr 1e-3 constant for decay_start_epoch = 1 epoch, then x0.97 per epoch; D's lr constant
    np.testing.assert_allclose(log["lr_g"], 1e-3 * 0.97 ** log["epoch"], rtol=1e-5)
    assert log["epoch"].max() >= 5 and (log["lr_d"] == 1e-3).all()
    ckpts = list_checkpoints(checkpoint_dir(gan_full))
    assert [p.name for p in ckpts] == ["step_000000100.pt", "step_000000200.pt"]
    sidecar = json.loads(ckpts[-1].with_suffix(".json").read_text())
    assert sidecar["step"] == 200 and sidecar["seed"] == 5 and sidecar["variant"] == "full"
    assert sidecar["styles"] == ["tired", "zombie"] and len(sidecar["mean"]) == 66 and sidecar["device"] == "cpu"
    for path in [refined, *ckpts, *list_checkpoints(checkpoint_dir(refined))]:
        assert isinstance(torch.load(path, weights_only=True), dict), path
    with np.load(gan_full, allow_pickle=False) as arrays:  # the model file: pickle-free npz
        assert "meta" in arrays and "generator/posture_prior" in arrays
    state = torch.load(ckpts[-1], weights_only=True)
    assert {"generator", "discriminator", "opt_g", "opt_d", "sched_g", "rng", "step"} <= set(state)


def test_variants_and_adversarial_kinds_train(shards, refined, tmp_path) -> None:
    no_recon = resolve_config(BASE, "no_recon")["gan"]["weights"]
    assert all(no_recon[k] == 0 for k in losses.RECONSTRUCTION_TERMS) and no_recon["refine"] == 0.0
    default = resolve_config(BASE)
    assert default["gan"]["weights"]["refine"] == 0 and default["inference"]["refine_mode"] == "none"
    with_refine = resolve_config(BASE, "with_refine")
    assert with_refine["gan"]["weights"]["refine"] == 5.0 and with_refine["inference"]["refine_mode"] == "delta"
    baseline = resolve_config(BASE, "baseline")
    assert not baseline["generator"]["keep_root"] and baseline["discriminator"]["inputs"] == "all"
    assert variant_names()[:3] == ("full", "no_recon", "with_refine")
    with pytest.raises(ValueError, match="full, no_recon, with_refine"):
        resolve_config(BASE, "no_gan")
    for variant, kind in (("no_recon", "bce"), ("with_refine", "hinge")):
        cfg = {**BASE, "gan": {"max_steps": 4, "adversarial": kind}}
        out = tmp_path / variant / "gan.npz"
        train_gan(shards / "index.parquet", shards / "stats.npz", refined, out, out.with_suffix(".csv"),
                  out.with_suffix(".png"), cfg, variant, seed=1, device="cpu")  # fmt: skip
        model = load_trained(out)
        assert model.variant == variant and model.config["gan"]["adversarial"] == kind
        log = read_log(out.with_suffix(".csv"))
        assert np.isfinite(log["refine"]).all() and np.isfinite(log["bone_length"]).all()  # logged, unweighted
        assert (log["gp"] == 0).all()


def test_nan_loss_stops_with_step_and_keeps_last_checkpoint(shards, refined, tmp_path, monkeypatch) -> None:
    calls = {"n": 0}
    real = losses.refinement_loss

    def poisoned(a, b):
        calls["n"] += 1
        out = real(a, b)
        return out * float("nan") if calls["n"] == 7 else out

    monkeypatch.setattr(losses, "refinement_loss", poisoned)
    out = tmp_path / "gan.npz"
    cfg = {**BASE, "gan": {"max_steps": 20, "checkpoint_every": 5}}
    # with_refine: the refinement term is weighted there (in the default model it is only logged, weight 0)
    with pytest.raises(TrainingDivergedError, match=r"generator loss is nan at step 7 .*refine=nan.*step_000000005"):
        train_gan(shards / "index.parquet", shards / "stats.npz", refined, out, tmp_path / "g.csv",
                  tmp_path / "g.png", cfg, "with_refine", seed=1, device="cpu")  # fmt: skip
    assert not out.exists()
    ckpts = list_checkpoints(checkpoint_dir(out))
    assert [p.name for p in ckpts] == ["step_000000005.pt"]
    assert torch.load(ckpts[0], weights_only=True)["step"] == 5


def test_refine_nan_loss_stops_with_step(shards, tmp_path, monkeypatch) -> None:
    import reslgan.train.refine as refine_mod

    calls = {"n": 0}
    real = refine_mod.F.mse_loss

    class PoisonedF:
        @staticmethod
        def mse_loss(a, b, **kw):
            calls["n"] += 1
            return real(a, b, **kw) + (float("inf") if calls["n"] == 4 else 0.0)

    monkeypatch.setattr(refine_mod, "F", PoisonedF)
    cfg = {**BASE, "refine": {"max_steps": 10, "checkpoint_every": 2, "val_every": 100}}
    out = tmp_path / "refine.pt"
    with pytest.raises(TrainingDivergedError, match=r"loss is inf at step 4 \(epoch 0\).*step_000000002\.pt"):
        pretrain_refine(shards / "index.parquet", shards / "stats.npz", out, tmp_path / "r.csv", tmp_path / "r.png",
                        cfg, seed=1, device="cpu")  # fmt: skip
    assert not out.exists() and [p.name for p in list_checkpoints(checkpoint_dir(out))] == ["step_000000002.pt"]


_RUNNER = """
import json, os, signal, sys
import torch
torch.set_num_threads(1)
from reslgan.train import data
from reslgan.train.gan import train_gan
from reslgan.train.refine import pretrain_refine
a = json.loads(sys.argv[1])
def killing(cls):
    orig = cls.batch
    def batch(self, step):
        if step == a["kill_at"]:
            os.kill(os.getpid(), signal.SIGKILL)
        return orig(self, step)
    cls.batch = batch
if a["kill"] == "refine":
    killing(data.RefineBatches)
if a["kill"] == "gan":
    killing(data.GanBatches)
out = a["out"]
pretrain_refine(a["index"], a["stats"], out + "/refine.pt", out + "/refine.csv", out + "/refine.png", a["cfg"], 7,
                "cpu")
if a["gan"]:
    train_gan(a["index"], a["stats"], out + "/refine.pt", out + "/gan.npz", out + "/gan.csv", out + "/gan.png",
              a["cfg"], "full", 7, "cpu")
"""


def test_sigkill_and_rerun_resumes_bit_identically(shards, tmp_path) -> None:
    cfg = {**BASE, "refine": {"max_steps": 24, "checkpoint_every": 5, "epochs": 100},
           "gan": {"max_steps": 24, "checkpoint_every": 5, "epochs": 100}}  # fmt: skip
    script = tmp_path / "runner.py"
    script.write_text(_RUNNER)

    def run(out: Path, kill: str | None, gan: bool) -> int:
        out.mkdir(exist_ok=True)
        args = {"index": str(shards / "index.parquet"), "stats": str(shards / "stats.npz"), "out": str(out),
                "cfg": cfg, "kill": kill, "kill_at": 13, "gan": gan}  # fmt: skip
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        return subprocess.run([sys.executable, str(script), json.dumps(args)], env=env, capture_output=True,
                              timeout=120).returncode  # fmt: skip

    whole, broken = tmp_path / "whole", tmp_path / "broken"
    assert run(whole, None, True) == 0
    assert run(broken, "refine", False) == -9  # SIGKILLed during refine step 14
    assert [p.name for p in list_checkpoints(broken / "refine.ckpt")] == ["step_000000005.pt", "step_000000010.pt"]
    assert run(broken, "gan", True) == -9  # refine resumed and finished; GAN SIGKILLed during step 14
    assert [p.name for p in list_checkpoints(broken / "gan.ckpt")] == ["step_000000005.pt", "step_000000010.pt"]
    assert run(broken, None, True) == 0  # GAN resumed from step 10

    a, b = torch.load(whole / "refine.pt", weights_only=True), torch.load(broken / "refine.pt", weights_only=True)
    assert a["refine"].keys() == b["refine"].keys()
    for param in a["refine"]:
        assert torch.equal(a["refine"][param], b["refine"][param]), f"refine.pt:{param} differs after resume"
    with np.load(whole / "gan.npz", allow_pickle=False) as a, np.load(broken / "gan.npz", allow_pickle=False) as b:
        assert a.files == b.files
        for name in a.files:
            if name != "meta":
                assert np.array_equal(a[name], b[name]), f"gan.npz:{name} differs after resume"
    for name in ("refine.csv", "gan.csv"):
        la, lb = read_log(whole / name), read_log(broken / name)
        assert la["step"].tolist() == lb["step"].tolist() == list(range(1, 25))
        for col in la:
            if col not in ("seconds", "data_wait_s"):
                np.testing.assert_array_equal(la[col], lb[col], err_msg=f"{name}:{col}")


def test_changed_config_starts_over(shards, tmp_path) -> None:
    out = tmp_path / "refine.pt"
    args = (shards / "index.parquet", shards / "stats.npz", out, tmp_path / "r.csv", tmp_path / "r.png")
    pretrain_refine(*args, {**BASE, "refine": {"max_steps": 6, "checkpoint_every": 3}}, seed=1, device="cpu")
    pretrain_refine(*args, {**BASE, "refine": {"max_steps": 4, "checkpoint_every": 3, "lr": 5e-4}}, seed=1,
                    device="cpu")  # fmt: skip
    assert read_log(tmp_path / "r.csv")["step"].tolist() == [1, 2, 3, 4]
    assert torch.load(out, weights_only=True)["meta"]["config"]["refine"]["lr"] == 5e-4


def test_config_presets_and_validation(monkeypatch) -> None:
    assert set(PRESET_NAMES) == {"default", "paper", "ci"}
    paper = resolve_config({"preset": "paper"})
    assert paper["gan"]["lr_g"] == paper["gan"]["lr_d"] == paper["refine"]["lr"] == 1e-5
    assert paper["gan"]["decay_start_epoch"] == 200
    default = resolve_config(None)
    assert default["preset"] == "default" and default["gan"]["adversarial"] == "wgan-gp"
    assert resolve_config({"gan": {"weights": {"refine": 0.5}}})["gan"]["weights"]["bone_length"] == 300000.0
    with pytest.raises(ValueError, match=r"gan\.weigths"):
        resolve_config({"gan": {"weigths": {}}})
    with pytest.raises(ValueError, match="unknown training preset"):
        resolve_config({"preset": "huge"})
    with pytest.raises(ValueError, match="wgan-gp, bce or hinge"):
        resolve_config({"gan": {"adversarial": "lsgan"}})
    monkeypatch.setenv("RESLGAN_DEVICE", "cpu")
    assert resolve_device("auto") == torch.device("cpu")
    if not torch.cuda.is_available():
        monkeypatch.setenv("RESLGAN_DEVICE", "cuda")
        with pytest.raises(RuntimeError, match="CUDA is not available"):
            resolve_device("auto")
        monkeypatch.delenv("RESLGAN_DEVICE")
        assert resolve_device("auto") == torch.device("cpu")


def test_missing_target_styles_is_a_clear_error(shards, refined, tmp_path) -> None:
    cfg = {**BASE, "gan": {"max_steps": 2, "min_windows_per_style": 10_000}}
    with pytest.raises(ValueError, match=r"no target style has >= 10000 train windows besides 'neutral'"):
        train_gan(shards / "index.parquet", shards / "stats.npz", refined, tmp_path / "g.pt", tmp_path / "g.csv",
                  tmp_path / "g.png", cfg, "full", seed=1, device="cpu")  # fmt: skip
