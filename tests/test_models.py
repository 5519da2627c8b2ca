"""Networks, losses and model files: shapes, gradient flow, the residual identity, loss behaviour."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from reslgan.data import features
from reslgan.data.windows import window_starts
from reslgan.mocap.kinematics import forward_kinematics
from reslgan.mocap.skeleton import CANONICAL
from reslgan.train import losses
from reslgan.train.models import (
    Discriminator,
    DiscriminatorConfig,
    Generator,
    GeneratorConfig,
    RefineConfig,
    RefineNet,
    ResidualLSTMStack,
    load_refine,
    load_trained,
    refine_windowed,
    save_refine,
    save_trained,
)

FPS = 30.0
SMALL_G = GeneratorConfig(enc_hidden=24, hidden=16)
SMALL_D = DiscriminatorConfig(channels=12)
SMALL_R = RefineConfig(channels=(12, 10), dropout=0.0)


def _random_clip(rng: np.random.Generator, n_frames: int = 40) -> np.ndarray:
    """Features (T, 66) of a random smooth motion on the canonical skeleton (exact canonical bones)."""
    t = np.arange(n_frames) / FPS
    rotvec = 0.3 * np.sin(2 * np.pi * rng.uniform(0.5, 1.5, (1, 21, 3)) * t[:, None, None] + rng.uniform(0, 6, (21, 3)))
    rotvec[:, 0] = [0.0, 1.0, 0.0] * (0.4 * t[:, None])  # the root turns slowly about +Y
    quats = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_quat().reshape(n_frames, 21, 4)
    trans = np.broadcast_to(CANONICAL.offsets, (n_frames, 21, 3)).copy()
    trans[:, 0] = np.stack([0.3 * t, np.full(n_frames, 0.95), 1.2 * t], axis=1)
    return features.encode(forward_kinematics(CANONICAL, quats, trans)[0], FPS)


pytestmark = pytest.mark.usefixtures("torch_one_thread")


@pytest.fixture(scope="module")
def clips() -> np.ndarray:
    rng = np.random.default_rng(0)
    return np.stack([_random_clip(rng) for _ in range(4)]).astype(np.float32)


@pytest.fixture(scope="module")
def stats(clips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    flat = clips.reshape(-1, 66)
    return flat.mean(0).astype(np.float32), np.maximum(flat.std(0), 1e-3).astype(np.float32)


def _assert_all_grads(module: torch.nn.Module) -> None:
    for name, p in module.named_parameters():
        assert p.grad is not None, f"{name} got no gradient"
        assert p.grad.abs().sum() > 0, f"{name} got an all-zero gradient"


def test_generator_shapes_any_length_and_gradients() -> None:
    torch.manual_seed(0)
    gen = Generator(3, SMALL_G)
    for t in (2, 17, 120):
        assert gen(torch.randn(2, t, 66), torch.tensor([0, 2])).shape == (2, t, 66)
    x = torch.randn(3, 25, 66)
    (gen(x, torch.tensor([0, 1, 2])) ** 2).sum().backward()
    _assert_all_grads(gen)
    with pytest.raises(ValueError, match=r"\(B, T, 66\)"):
        gen(torch.randn(2, 5, 60), torch.tensor([0, 1]))


def test_generator_starts_near_identity_and_depends_on_style() -> None:
    torch.manual_seed(0)
    gen = Generator(2, SMALL_G)
    x = torch.randn(2, 30, 66)
    a, b = gen(x, torch.tensor([0, 0])), gen(x, torch.tensor([1, 1]))
    assert (a - x).abs().mean() < 0.1 * x.abs().mean()  # small last layer: M ~ I before training
    assert not torch.allclose(a, b)  # the style embedding changes the output


def test_keep_root_passes_the_root_channels_through_exactly() -> None:
    torch.manual_seed(0)
    gen = Generator(2, GeneratorConfig(enc_hidden=24, hidden=16, keep_root=True, output_init_scale=5.0))
    x = torch.randn(3, 40, 66)
    y = gen(x, torch.tensor([0, 1, 1]))
    assert torch.equal(y[..., 63:], x[..., 63:])  # bit for bit: G predicts only the 63 local-pose values
    assert (y[..., :63] - x[..., :63]).abs().mean() > 1e-2
    assert gen.dec_linear[-1].out_features == 63
    (y**2).sum().backward()
    _assert_all_grads(gen)


def test_smoothing_low_passes_the_change_and_keeps_constants() -> None:
    from reslgan.train.models.refine import gaussian_kernel, refine_output, smooth_time

    kernel = gaussian_kernel(2.0)
    assert kernel.shape == (13,) and kernel.sum().item() == pytest.approx(1.0)
    const = torch.full((1, 30, 3), 0.7)
    assert torch.allclose(smooth_time(const, 2.0), const, atol=1e-6)  # replicated edges: no droop at the ends
    assert torch.equal(smooth_time(const, 0.0), const)  # sigma 0: off
    t = torch.arange(240, dtype=torch.float32)[None, :, None]
    slow, fast = torch.sin(2 * torch.pi * t / 60), torch.sin(2 * torch.pi * t / 4)  # 1 Hz and 15 Hz at 60 fps
    gain = {name: smooth_time(x, 2.0)[:, 20:-20].std().item() / x[:, 20:-20].std().item()
            for name, x in (("slow", slow), ("fast", fast))}  # fmt: skip
    assert gain["slow"] > 0.97 and gain["fast"] < 0.01  # style-rate motion passes, frame-rate jitter does not
    torch.manual_seed(0)
    neutral = torch.randn(1, 120, 66)  # white noise: the input's own detail is kept, however rough
    motion = neutral + 0.3 * slow[:, :120].expand(1, 120, 66) + 0.1 * torch.randn(1, 120, 66)
    with pytest.raises(ValueError, match="unknown refine mode 'sharp'"):
        refine_output("sharp", None, motion, neutral)
    out = refine_output("none", None, motion, neutral, smooth_sigma=3.0)
    change, raw = (out - neutral)[:, 20:-20], (motion - neutral)[:, 20:-20]
    accel = {n: c.diff(dim=1).diff(dim=1).abs().mean().item() for n, c in (("out", change), ("raw", raw))}
    assert accel["out"] < 0.05 * accel["raw"]  # the change's frame-rate noise is gone ...
    target = 0.3 * slow[:, 20:100]
    assert (change - target).abs().mean() < 0.4 * (raw - target).abs().mean()  # ... its slow part is kept
    assert torch.equal(refine_output("delta", lambda m: 2 * m, neutral, neutral, smooth_sigma=3.0), neutral)


def test_pose_discriminator_ignores_the_root_velocities() -> None:
    torch.manual_seed(0)
    disc = Discriminator(2, DiscriminatorConfig(channels=12, inputs="pose"))
    x = torch.randn(2, 30, 66)
    faster = x.clone()
    faster[..., 63:] += 3.0  # another speed and turning rate, the same local pose
    style = torch.tensor([0, 1])
    assert torch.equal(disc(x, style), disc(faster, style))
    assert not torch.equal(Discriminator(2, SMALL_D)(x, style), Discriminator(2, SMALL_D)(faster, style))
    with pytest.raises(ValueError, match="discriminator inputs must be one of all, pose"):
        DiscriminatorConfig(inputs="root")


def test_refine_modes() -> None:
    from reslgan.train.models import refine_output

    torch.manual_seed(0)
    refine = RefineNet(SMALL_R).eval()
    i = torch.randn(1, 40, 66)
    m = i + 0.1 * torch.randn(1, 40, 66)
    with torch.no_grad():
        assert torch.equal(refine_output("full", refine, m, i), refine(m))
        assert torch.equal(refine_output("none", refine, m, i), m)
        # delta: R refines only the change, so an unchanged input comes back exactly
        assert torch.equal(refine_output("delta", refine, i, i), i)
        assert torch.allclose(refine_output("delta", refine, m, i), i + refine(m) - refine(i), atol=1e-6)
    with pytest.raises(ValueError, match="full, delta, none"):
        refine_output("half", refine, m, i)
    linear = RefineNet(RefineConfig(channels=(12, 10), dropout=0.0, upsample="linear")).eval()
    linear.load_state_dict(refine.state_dict())
    with torch.no_grad():  # nearest upsampling leaves a step every 4 frames; linear does not
        steps = {n: r(i).diff(dim=1).diff(dim=1).abs().mean().item()
                 for n, r in (("nearest", refine), ("linear", linear))}  # fmt: skip
    assert steps["linear"] < steps["nearest"]


def test_residual_stack_is_identity_when_lstms_output_zero() -> None:
    torch.manual_seed(0)
    stack = ResidualLSTMStack(8, 2)
    h = torch.randn(3, 11, 8)
    assert not torch.equal(stack(h), h)
    with torch.no_grad():
        for p in stack.parameters():
            p.zero_()  # gates sigmoid(0) = 0.5, cell candidate tanh(0) = 0 -> c = 0, LSTM(h) = 0
    assert torch.equal(stack(h), h)
    assert sum(p.numel() for p in stack.parameters()) == 2 * sum(p.numel() for p in torch.nn.LSTM(8, 8).parameters())


def test_discriminator_shapes_and_gradients() -> None:
    torch.manual_seed(0)
    disc = Discriminator(3, SMALL_D)
    for t in (2, 9, 120):
        assert disc(torch.randn(4, t, 66), torch.tensor([0, 1, 2, 0])).shape == (4,)
    disc(torch.randn(3, 40, 66), torch.tensor([0, 1, 2])).sum().backward()
    _assert_all_grads(disc)
    with pytest.raises(ValueError, match="T>=2"):
        disc(torch.randn(2, 1, 66), torch.tensor([0, 1]))


def test_discriminator_difference_module_sees_adjacent_frame_changes() -> None:
    """A constant offset on every frame leaves the difference module's input, x[t+1] - x[t], unchanged."""
    torch.manual_seed(0)
    disc = Discriminator(1, SMALL_D)
    x = torch.randn(1, 32, 66)
    seen = {}
    disc.difference.register_forward_hook(lambda mod, inp, out: seen.__setitem__("diff", inp[0]))
    disc(x, torch.tensor([0]))
    assert torch.equal(seen["diff"], x[:, 1:] - x[:, :-1])
    a = disc.difference(x[:, 1:] - x[:, :-1])
    shifted = x + 0.5
    assert torch.allclose(disc.difference(shifted[:, 1:] - shifted[:, :-1]), a, atol=1e-6)
    assert not torch.allclose(disc.feature(shifted), disc.feature(x))


def test_refine_any_length_encode_and_gradients() -> None:
    torch.manual_seed(0)
    refine = RefineNet(SMALL_R)
    assert refine.factor == 4
    for t in (1, 5, 33, 120):
        assert refine(torch.randn(2, t, 66)).shape == (2, t, 66)
        acts = refine.encode(torch.randn(2, t, 66))
        assert [a.shape for a in acts] == [(2, 12, -(-t // 4) * 2), (2, 10, -(-t // 4))]
    (refine(torch.randn(2, 30, 66)) ** 2).sum().backward()
    _assert_all_grads(refine)


def test_refine_windowed_blends_exactly_and_matches_short_clips() -> None:
    identity = torch.nn.Identity()
    x = torch.randn(203, 66, dtype=torch.float64)
    assert window_starts(203, 64, 32)[-1] == 203 - 64
    assert torch.allclose(refine_windowed(identity, x, 64, 32), x, atol=1e-12)  # weights sum back to 1
    torch.manual_seed(0)
    refine = RefineNet(SMALL_R).eval()
    short = torch.randn(40, 66)
    assert torch.equal(refine_windowed(refine, short, 64), refine(short[None])[0])
    assert refine_windowed(refine, torch.randn(500, 66), 64).shape == (500, 66)


def test_reconstruction_loss_zero_for_identity_and_monotone_in_damage(clips, stats) -> None:
    mean, std = stats
    rec = losses.ReconstructionLoss(torch.from_numpy(mean), torch.from_numpy(std), FPS)
    raw = torch.from_numpy(clips)
    neutral = (raw - rec.mean) / rec.std
    terms = rec(neutral, neutral)
    assert set(terms) == set(losses.RECONSTRUCTION_TERMS) - set(losses.FOOT_TERMS)  # no contacts given
    for key in ("root_velocity", "trajectory", "joint_velocity"):
        assert terms[key].item() == 0.0
    assert terms["bone_length"].item() < 1e-12  # float32 positions, exact canonical bones

    weights = dict.fromkeys(losses.RECONSTRUCTION_TERMS, 1.0)
    prev_total, prev = -1.0, dict.fromkeys(terms, -1.0)
    assert rec(neutral, neutral, torch.ones(*clips.shape[:2], 4))["foot_contact"].item() == 0.0
    for k in range(6):  # trajectory damage: the root drifts forward faster and turns
        damaged = raw.clone()
        damaged[..., 64] += 0.1 * k
        damaged[..., 63] += 0.05 * k
        t = rec((damaged - rec.mean) / rec.std, neutral)
        total = losses.weighted_sum(t, weights).item()
        assert total > prev_total
        assert t["root_velocity"].item() > prev["root_velocity"] and t["trajectory"].item() > prev["trajectory"]
        prev_total, prev = total, {k2: v.item() for k2, v in t.items()}

    prev_total, prev_bone = -1.0, -1.0
    for k in range(6):  # bone damage: the skeleton grows about the root
        damaged = raw.clone()
        damaged[..., :63] *= 1.0 + 0.04 * k
        t = rec((damaged - rec.mean) / rec.std, neutral)
        total = losses.weighted_sum(t, weights).item()
        assert t["bone_length"].item() > prev_bone and total > prev_total
        prev_total, prev_bone = total, t["bone_length"].item()
    # bones 16 % too long: the mean squared error is (0.16 * L)^2 averaged over the canonical bones
    expected = float(np.mean((0.2 * CANONICAL.bone_lengths()[1:]) ** 2))
    assert prev_bone == pytest.approx(expected, rel=1e-3)


def test_foot_terms_measure_a_planted_foot_that_slides_or_floats(clips, stats) -> None:
    """Left toe planted on every frame (the others in the air): sliding it at v m/s costs v^2, lifting it h, h^2."""
    mean, std = stats
    rec = losses.ReconstructionLoss(torch.from_numpy(mean), torch.from_numpy(std), FPS)
    raw = torch.from_numpy(clips).double()
    raw[..., 63] = 0.0  # no turning: the character's frame does not rotate, so local x is a fixed world direction
    rec = rec.double()
    contacts = torch.zeros(*clips.shape[:2], 4, dtype=torch.float64)
    contacts[..., 1] = 1.0  # LeftToeBase
    toe = 3 * CANONICAL.index("LeftToeBase")
    t = torch.arange(clips.shape[1], dtype=torch.float64) / FPS
    slid, lifted = raw.clone(), raw.clone()
    slid[..., toe] += 0.3 * t  # local x: sideways in the character's frame, 0.3 m/s
    lifted[..., toe + 1] += 0.02
    norm = (raw - rec.mean) / rec.std
    for damaged, key, expected in ((slid, "foot_contact", 0.3**2), (lifted, "foot_height", 0.02**2)):
        terms = rec((damaged - rec.mean) / rec.std, norm, contacts)
        assert terms[key].item() == pytest.approx(expected, rel=1e-6)
    # contacts elsewhere: the same damage is free (only the input's planted feet are held)
    contacts[..., 1], contacts[..., 3] = 0.0, 1.0
    assert rec((slid - rec.mean) / rec.std, norm, contacts)["foot_contact"].item() == pytest.approx(0.0, abs=1e-12)


def test_adversarial_losses_values() -> None:
    real, fake = torch.tensor([2.0, 0.0]), torch.tensor([-1.0, 1.0])
    assert losses.d_adversarial(real, fake, "wgan-gp").item() == pytest.approx(0.0 - 1.0)
    assert losses.g_adversarial(fake, "wgan-gp").item() == pytest.approx(0.0)
    assert losses.d_adversarial(real, fake, "hinge").item() == pytest.approx((0 + 1) / 2 + (0 + 2) / 2)
    sp = torch.nn.functional.softplus
    assert losses.d_adversarial(real, fake, "bce").item() == pytest.approx((sp(-real).mean() + sp(fake).mean()).item())
    assert losses.g_adversarial(fake, "bce").item() == pytest.approx(sp(-fake).mean().item())
    with pytest.raises(ValueError, match="wgan-gp, bce, hinge"):
        losses.d_adversarial(real, fake, "lsgan")


def test_gradient_penalty_of_linear_critics() -> None:
    torch.manual_seed(0)
    real, fake = torch.randn(5, 7, 66), torch.randn(5, 7, 66)
    w = torch.randn(7, 66)
    unit = w / w.norm()
    assert losses.gradient_penalty(lambda z: (z * unit).sum((1, 2)), real, fake).item() == pytest.approx(0.0, abs=1e-10)
    assert losses.gradient_penalty(lambda z: (z * 3 * unit).sum((1, 2)), real, fake).item() == pytest.approx(4.0)


def test_weighted_sum_skips_zero_weights() -> None:
    terms = {"a": torch.tensor(2.0), "b": torch.tensor(float("nan")), "c": torch.tensor(3.0)}
    assert losses.weighted_sum(terms, {"a": 1.0, "b": 0.0, "c": 2.0}).item() == 8.0


def _meta(mean: np.ndarray, std: np.ndarray, variant: str) -> dict:
    return {
        "styles": ["tired", "zombie"], "neutral": "neutral", "mean": mean.tolist(), "std": std.tolist(),
        "generator_config": SMALL_G.to_dict(), "refine_config": SMALL_R.to_dict(), "variant": variant,
        "fps": FPS, "refine_window": 32, "refine_hop": 16, "config": {"preset": "ci"},
    }  # fmt: skip


def test_model_files_load_weights_only_and_stylize(tmp_path, clips, stats) -> None:
    mean, std = stats
    torch.manual_seed(0)
    gen, refine = Generator(2, SMALL_G).eval(), RefineNet(SMALL_R).eval()
    for variant in ("full", "no_refine"):  # files without refine_mode: full -> R(M), no_refine -> M
        path = tmp_path / f"{variant}.npz"
        save_trained(path, gen, refine, _meta(mean, std, variant))
        with np.load(path, allow_pickle=False) as raw:  # plain arrays and one JSON record, no pickle
            assert '"format": "reslgan-model"' in str(raw["meta"]) and '"tired", "zombie"' in str(raw["meta"])
        model = load_trained(path)
        assert model.styles == ["tired", "zombie"] and model.variant == variant and model.fps == FPS
        clip = np.concatenate([clips[0], clips[1]]).astype(np.float64)  # 80 frames: several refine windows
        out = model.stylize(clip, "zombie")
        assert out.shape == clip.shape and out.dtype == np.float64 and np.isfinite(out).all()
        with torch.no_grad():
            x = torch.from_numpy(((clip - mean) / std).astype(np.float32))
            m = gen(x[None], torch.tensor([1]))[0]
            expected = m if variant == "no_refine" else refine_windowed(refine, m, 32, 16)
        np.testing.assert_allclose(out, expected.numpy() * std + mean, rtol=1e-5, atol=1e-5)
        with pytest.raises(ValueError, match="tired, zombie"):
            model.stylize(clip, "happy")

    # A keep-root model in delta mode: the root channels come back as the input's float64 values.
    keep = Generator(2, GeneratorConfig(enc_hidden=24, hidden=16, keep_root=True)).eval()
    save_trained(tmp_path / "keep.npz", keep, refine, {**_meta(mean, std, "full"), "refine_mode": "delta",
                                                      "generator_config": keep.config.to_dict()})  # fmt: skip
    model = load_trained(tmp_path / "keep.npz")
    assert model.refine_mode == "delta"
    clip = np.concatenate([clips[0], clips[1]]).astype(np.float64)
    out = model.stylize(clip, "tired")
    assert np.array_equal(out[:, 63:], clip[:, 63:]) and np.abs(out[:, :63] - clip[:, :63]).max() > 1e-4

    rpath = tmp_path / "refine.pt"
    save_refine(rpath, refine, {"refine_config": SMALL_R.to_dict(), "mean": mean.tolist(), "std": std.tolist(),
                                "fps": FPS, "window": 32, "styles": ["neutral", "tired"]})  # fmt: skip
    assert torch.load(rpath, weights_only=True)["format"] == "reslgan-refine-v1"
    trained = load_refine(rpath)
    acts = trained.refine.encode(torch.from_numpy(clips[0])[None])
    assert [tuple(a.shape) for a in acts] == [(1, 12, 20), (1, 10, 10)]
    assert trained.window == 32 and trained.styles == ["neutral", "tired"]
    with pytest.raises(ValueError, match="reslgan-gan-v1"):
        load_trained(rpath)
