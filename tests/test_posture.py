"""The posture prior, the weight average of G and style strength, checked with real values."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from reslgan.data.features import N_POSE
from reslgan.inference.posture import (
    MAX_PERFORMER_OFFSET_M,
    NeutralReference,
    clip_posture,
    offset_size,
    performer_offsets,
    performer_posture,
    posture_offsets,
    root_descriptors,
    window_posture_offsets,
)
from reslgan.train.data import GanBatches, WindowSet
from reslgan.train.models import Generator, GeneratorConfig, check_strength, refine_output


def _windows(n: int, speed: float, pose: float, w: int = 20) -> np.ndarray:
    x = np.zeros((n, w, 66))
    x[..., :N_POSE] = pose
    x[..., 64] = speed  # forward velocity (m/s)
    return x


def test_plain_offset_is_the_difference_of_the_means() -> None:
    windows = np.concatenate([_windows(4, 1.2, 0.0), _windows(3, 0.8, -0.05)])  # tired: hips 5 cm lower
    styles = np.array(["neutral"] * 4 + ["tired"] * 3)
    out = window_posture_offsets(windows, styles, "neutral", ["tired"], "plain")
    assert out.shape == (1, N_POSE)
    np.testing.assert_allclose(out, -0.05)
    assert np.all(window_posture_offsets(windows, styles, "neutral", ["tired"], "none") == 0.0)


def test_speed_pairing_compares_a_style_with_neutral_motion_at_the_same_speed() -> None:
    # Neutral walks lean further forward the faster they go (pose = 0.1 * speed); the style's walk is slow and
    # adds a constant 3 cm. Plain means mix the speed effect in; the speed-paired offset is the 3 cm alone.
    speeds = np.array([0.6, 0.8, 1.0, 1.2, 1.4, 1.6])
    neutral = np.concatenate([_windows(1, v, 0.1 * v) for v in speeds])
    style = np.concatenate([_windows(1, v, 0.1 * v + 0.03) for v in (0.6, 0.8)])
    windows = np.concatenate([neutral, style])
    styles = np.array(["neutral"] * len(speeds) + ["old"] * 2)
    desc = root_descriptors(windows)
    np.testing.assert_allclose(desc[:, 0], [*speeds, 0.6, 0.8])
    paired = posture_offsets(windows[..., :N_POSE].mean(1), desc, styles, "neutral", ["old"], "speed", k=1)
    plain = posture_offsets(windows[..., :N_POSE].mean(1), desc, styles, "neutral", ["old"], "plain")
    # each neutral window is paired with the nearest-speed old window: offsets 0.03 + 0.1 * (v_old - v)
    nearest = np.array([0.6, 0.8, 0.8, 0.8, 0.8, 0.8])
    np.testing.assert_allclose(paired[0], np.mean(0.03 + 0.1 * (nearest - speeds)))
    np.testing.assert_allclose(plain[0], 0.03 + 0.1 * (0.7 - speeds.mean()))


def test_offsets_on_walks_leave_other_actions_out() -> None:
    """A neutral jump (pose 0.3) must not count: only the walks' offset (-0.05) is the style's; a style with no
    walk falls back to all of its windows."""
    windows = np.concatenate([_windows(4, 1.2, 0.0), _windows(2, 1.2, 0.3), _windows(3, 1.2, -0.05),
                              _windows(2, 1.2, 0.1)])  # fmt: skip
    styles = np.array(["neutral"] * 6 + ["tired"] * 3 + ["zombie"] * 2)
    actions = np.array(["walk"] * 4 + ["other"] * 2 + ["walk", "turn", "walk"] + ["other"] * 2)
    out = window_posture_offsets(windows, styles, "neutral", ["tired", "zombie"], "plain", actions=actions)
    np.testing.assert_allclose(out[0], -0.05)
    np.testing.assert_allclose(out[1], 0.1)  # zombie vs the neutral walks
    mixed = window_posture_offsets(windows, styles, "neutral", ["tired"], "plain")
    np.testing.assert_allclose(mixed[0], -0.05 - 0.1)  # all windows: the jumps pull the neutral mean to 0.1


def test_offsets_name_what_is_missing() -> None:
    windows, styles = _windows(2, 1.0, 0.0), np.array(["neutral", "neutral"])
    with pytest.raises(ValueError, match="no windows of style 'old'"):
        window_posture_offsets(windows, styles, "neutral", ["old"], "plain")
    with pytest.raises(ValueError, match="no windows of the neutral style 'calm'"):
        window_posture_offsets(windows, styles, "calm", ["neutral"], "plain")
    with pytest.raises(ValueError, match="unknown posture prior 'mean'"):
        window_posture_offsets(windows, styles, "neutral", ["neutral"], "mean")


def test_generator_adds_its_style_prior_to_the_pose_only() -> None:
    torch.manual_seed(0)
    gen = Generator(2, GeneratorConfig(keep_root=True, enc_hidden=16, hidden=16))
    with torch.no_grad():
        gen.dec_linear[-1].weight.zero_()  # G's own change is zero: the output is input + prior exactly
        prior = torch.zeros(2, N_POSE)
        prior[1, 1] = -0.5  # style 1 lowers the hips' height (normalised units)
        gen.posture_prior.copy_(prior)
    x = torch.randn(3, 12, 66)
    for sid in (0, 1):
        out = gen(x, torch.full((3,), sid))
        torch.testing.assert_close(out[..., :N_POSE], x[..., :N_POSE] + prior[sid], rtol=0, atol=0)
        torch.testing.assert_close(out[..., N_POSE:], x[..., N_POSE:], rtol=0, atol=0)
    assert "posture_prior" in gen.state_dict()


def test_strength_scales_the_change_and_zero_returns_the_input() -> None:
    torch.manual_seed(1)
    neutral = torch.randn(40, 66)
    motion = neutral + 0.2 * torch.sin(torch.linspace(0, 3, 40))[:, None]
    full = refine_output("none", None, motion, neutral, 3.0)
    np.testing.assert_array_equal(refine_output("none", None, motion, neutral, 3.0, 0.0).numpy(), neutral.numpy())
    torch.testing.assert_close(refine_output("none", None, motion, neutral, 3.0, 1.5) - neutral,
                               1.5 * (full - neutral), rtol=0, atol=1e-6)  # fmt: skip
    assert refine_output("full", lambda z: z * 2, motion, neutral, 0.0, 0.0).equal(neutral)
    assert check_strength(2) == 2.0
    for bad in (-0.1, 2.5, float("nan")):
        with pytest.raises(ValueError, match=r"style strength must be in \[0, 2\]"):
            check_strength(bad)


def test_the_published_generator_is_the_weight_average_of_the_steps() -> None:
    from reslgan.train import resolve_config
    from reslgan.train.data import GanBatch
    from reslgan.train.gan import GanTrainer
    from reslgan.train.models import RefineConfig, RefineNet

    torch.manual_seed(0)
    cfg = resolve_config({"preset": "ci", "gan": {"ema_decay": 0.9}})
    refine = RefineNet(RefineConfig(channels=(8, 8)))
    mean, std = np.zeros(66, np.float32), np.ones(66, np.float32)
    trainer = GanTrainer(cfg, 2, refine, mean, std, torch.device("cpu"))
    start = [p.detach().clone() for p in trainer.gen.parameters()]
    batch = GanBatch(0, torch.randn(4, 30, 66), torch.tensor([0, 1, 0, 1]), [torch.randn(4, 30, 66)],
                     torch.zeros(4, 30, 4))  # fmt: skip
    trainer.step(batch)
    for avg, p, p0 in zip(trainer.published.parameters(), trainer.gen.parameters(), start, strict=True):
        torch.testing.assert_close(avg, 0.9 * p0 + 0.1 * p, rtol=0, atol=1e-6)
    assert any(not torch.equal(p, p0) for p, p0 in zip(trainer.gen.parameters(), start, strict=True))
    off = GanTrainer(resolve_config({"preset": "ci", "gan": {"ema_decay": 0.0}}), 2, refine, mean, std,
                     torch.device("cpu"))  # fmt: skip
    assert off.published is off.gen and "ema" not in off.state_dict()


def test_performer_offsets_are_each_clips_posture_against_other_clips_at_its_speed() -> None:
    """Three neutral clips, pose = 0.1 * speed (faster walks lean further): clip b stands 4 cm lower than the
    others at any speed. Each clip's offset is its windows' mean pose minus that of its speed-nearest windows
    of the other clips: b -4 cm; a and c +2 cm (their nearest windows are half theirs, half b's)."""
    speeds = (0.8, 1.2)
    a = np.concatenate([_windows(1, v, 0.1 * v) for v in speeds])
    b = np.concatenate([_windows(1, v, 0.1 * v - 0.04) for v in speeds])
    c = np.concatenate([_windows(1, v, 0.1 * v) for v in speeds])
    clips = np.array(["a", "a", "b", "b", "c", "c"])
    out = performer_offsets(np.concatenate([a, b, c]), clips, k=2)
    assert out.shape == (3, N_POSE)
    np.testing.assert_allclose(out[:, 0], [0.02, -0.04, 0.02], atol=1e-12)  # rows in sorted clip order


def test_posture_jitter_shifts_inputs_and_keeps_every_other_draw() -> None:
    """gan.input_posture_jitter: each input gets one bank row x jitter; the neutral windows, the styles and the
    real windows drawn are those of a run without it (the shift is drawn last)."""
    rng = np.random.default_rng(0)
    windows = torch.from_numpy(rng.normal(size=(12, 10, 66)).astype(np.float32))
    styles = np.array(["neutral"] * 6 + ["old"] * 3 + ["tired"] * 3)
    data = WindowSet(windows, styles, np.zeros(66, np.float32), np.ones(66, np.float32))
    bank = rng.normal(size=(4, N_POSE))
    plain = GanBatches(data, "neutral", ["old", "tired"], 4, 2, seed=3)
    shifted = GanBatches(data, "neutral", ["old", "tired"], 4, 2, seed=3, performers=bank, jitter=0.5)
    off = GanBatches(data, "neutral", ["old", "tired"], 4, 2, seed=3, performers=bank, jitter=0.0)
    for step in range(3):
        p, s, o = plain.batch(step), shifted.batch(step), off.batch(step)
        assert torch.equal(p.neutral, s.neutral) and torch.equal(p.style, s.style)
        assert all(torch.equal(x, y) for x, y in zip(p.real, s.real, strict=True))
        assert p.posture_shift is None and o.posture_shift is None
        assert s.posture_shift.shape == (len(s.neutral), N_POSE)
        rows = np.abs(s.posture_shift.numpy()[:, None, :] - (0.5 * bank).astype(np.float32)[None]).max(-1)
        assert np.all(rows.min(1) == 0.0)  # every shift is exactly one bank row x 0.5


def test_trainer_gives_g_the_shifted_input_and_keeps_the_content_terms_on_the_window() -> None:
    """With a posture shift G sees the window plus the shift on the 63 pose channels (root channels untouched),
    and the content terms compare G's output with the window itself, not with the shifted input."""
    from reslgan.train import resolve_config
    from reslgan.train.data import GanBatch
    from reslgan.train.gan import GanTrainer
    from reslgan.train.models import RefineConfig, RefineNet

    torch.manual_seed(0)
    trainer = GanTrainer(resolve_config({"preset": "ci"}), 2, RefineNet(RefineConfig(channels=(8, 8))),
                         np.zeros(66, np.float32), np.ones(66, np.float32), torch.device("cpu"))  # fmt: skip
    seen: dict[str, torch.Tensor] = {}
    gen_forward, recon_forward = trainer.gen.forward, trainer.recon.forward

    def gen_spy(x: torch.Tensor, style: torch.Tensor) -> torch.Tensor:
        seen["g"] = x.detach().clone()
        return gen_forward(x, style)

    def recon_spy(motion: torch.Tensor, reference: torch.Tensor, contacts: torch.Tensor | None = None) -> dict:
        seen["recon"] = reference.detach().clone()
        return recon_forward(motion, reference, contacts)

    trainer.gen.forward, trainer.recon.forward = gen_spy, recon_spy
    neutral, shift = torch.randn(4, 30, 66), torch.randn(4, N_POSE)
    trainer.step(GanBatch(0, neutral, torch.tensor([0, 1, 0, 1]), [torch.randn(4, 30, 66)], torch.zeros(4, 30, 4),
                          shift))  # fmt: skip
    torch.testing.assert_close(seen["g"][..., :N_POSE], neutral[..., :N_POSE] + shift[:, None], rtol=0, atol=1e-6)
    assert torch.equal(seen["g"][..., N_POSE:], neutral[..., N_POSE:])
    assert torch.equal(seen["recon"], neutral)


# ------------------------------------------------------------------ the input performer's posture (--posture)


def _reference() -> NeutralReference:
    """Neutral walks that lean further forward the faster they go (pose = 0.1 * speed), 20-frame windows."""
    return NeutralReference.of_windows(np.concatenate([_windows(2, v, 0.1 * v) for v in (0.6, 0.9, 1.2, 1.5)]))


def test_clip_posture_is_the_clip_against_neutral_motion_at_its_speed() -> None:
    # A 50-frame clip at 1.2 m/s standing 4 cm off neutral on every pose channel: its posture is those 4 cm (the
    # plain mean of the reference would read 0.105 - 0.16 = -5.5 cm more), also for a clip shorter than a window.
    clip = _windows(1, 1.2, 0.12 + 0.04, w=50)[0]
    np.testing.assert_allclose(clip_posture(clip, _reference(), k=2), 0.04, atol=1e-12)
    np.testing.assert_allclose(clip_posture(clip[:7], _reference(), k=2), 0.04, atol=1e-12)
    assert offset_size(np.full(N_POSE, 0.04)) == pytest.approx(0.04 * np.sqrt(3))


def test_performer_posture_drops_a_posture_and_keeps_another_motion() -> None:
    # REFERENCE_K (16) windows at the clip's speed, and slower ones that lean less
    ref = NeutralReference.of_windows(np.concatenate([_windows(16, 1.2, 0.12), _windows(8, 0.6, 0.06)]))
    clip = _windows(1, 1.2, 0.12 + 0.03, w=50)[0]  # 5.2 cm per joint: a performer's way of standing
    np.testing.assert_allclose(performer_posture(clip, ref, "drop"), 0.03, atol=1e-12)
    assert performer_posture(clip, ref, "keep") is None
    assert performer_posture(clip, None, "drop") is None  # a model file without neutral windows
    squat = _windows(1, 1.2, 0.12 + 0.07, w=50)[0]  # 12 cm per joint: more than MAX_PERFORMER_OFFSET_M
    assert offset_size(np.full(N_POSE, 0.07)) > MAX_PERFORMER_OFFSET_M
    assert performer_posture(squat, ref, "drop") is None
    with pytest.raises(ValueError, match="unknown posture mode 'neutral'; choose one of drop, keep"):
        performer_posture(clip, ref, "neutral")
    with pytest.raises(ValueError, match=r"needs windows \(N >= 1, W, 66\)"):
        NeutralReference.of_windows(np.zeros((0, 20, 66)))


def _turning(n: int, rate: float, lean: float, w: int = 20) -> np.ndarray:
    """Windows at 1.2 m/s turning at ``rate`` rad/s (+: left) whose upper body sits ``lean`` m to the left (x)."""
    x = _windows(n, 1.2, 0.0, w)
    x[..., 63] = rate
    x[..., 3 * 9 : N_POSE : 3] = lean  # the trunk, head and arms (joints 9-20): local x, the character's left
    return x


def test_a_turns_lean_into_its_curve_is_not_taken_for_the_performers_posture() -> None:
    """Neutral walkers lean into a curve: 3 cm left on left turns, 3 cm right on right turns. A left turn that leans
    3 cm left stands as neutral turns to the left do: its own posture is zero, and ``--posture drop`` leaves its lean.
    Matched on the size of the turning rate alone, half its neighbours would be right turns: it would read 1.5 cm of
    the lean as the performer's own and take it off (a right turn then leaned left)."""
    ref = NeutralReference.of_windows(np.concatenate([_turning(16, -0.8, -0.03), _turning(16, 0.8, 0.03),
                                                      _turning(16, 0.0, 0.0)]))  # fmt: skip
    left = _turning(1, 0.8, 0.03, w=50)[0]
    np.testing.assert_allclose(clip_posture(left, ref), 0.0, atol=1e-12)
    np.testing.assert_allclose(clip_posture(_turning(1, -0.8, -0.03, w=50)[0], ref), 0.0, atol=1e-12)
    desc = root_descriptors(np.stack([left[:20], _turning(1, -0.8, -0.03)[0]]))
    np.testing.assert_allclose(desc[:, 2], [0.8, -0.8])  # the turning rate keeps its sign
    # a left turn leaning 2 cm further left than neutral left turns: those 2 cm are the performer's
    own = clip_posture(_turning(1, 0.8, 0.05, w=50)[0], ref)
    np.testing.assert_allclose(own.reshape(21, 3)[9:, 0], 0.02, atol=1e-12)
