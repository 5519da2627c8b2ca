"""The Gram-matrix optimisation baseline and the Gram style distance, on constructed motions."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from reslgan.data import features
from reslgan.evaluate import baselines
from reslgan.mocap.kinematics import forward_kinematics
from reslgan.mocap.skeleton import CANONICAL
from reslgan.train.models import RefineConfig, RefineNet

FPS = 60.0


pytestmark = pytest.mark.usefixtures("torch_one_thread")


def _walkish(frames: int, hz: float, leg_deg: float, arm_deg: float, lean_deg: float, speed: float) -> np.ndarray:
    """Canonical positions of a stylised in-place gait: swinging legs and arms, a forward lean, moving root."""
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * hz * t
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (frames, 21, 1))

    def rx(deg: np.ndarray) -> np.ndarray:
        return Rotation.from_euler("x", np.asarray(deg)[:, None], degrees=True).as_quat()

    quats[:, 1], quats[:, 5] = rx(leg_deg * np.sin(phase)), rx(-leg_deg * np.sin(phase))
    quats[:, 2], quats[:, 6] = rx(20 + 20 * np.sin(phase + 1)), rx(20 - 20 * np.sin(phase + 1))
    quats[:, 9] = rx(np.full(frames, lean_deg))
    arm = Rotation.from_euler("z", [[-70.0]], degrees=True)
    for j, sign in ((13, 1.0), (17, -1.0)):
        swing = Rotation.from_euler("x", (sign * arm_deg * np.sin(phase))[:, None], degrees=True)
        quats[:, j] = (swing * (arm if sign > 0 else arm.inv())).as_quat()
    trans = np.broadcast_to(CANONICAL.offsets, (frames, 21, 3)).copy()
    trans[:, 0] = np.stack([np.zeros(frames), np.full(frames, 0.9), speed * t], axis=-1)
    return forward_kinematics(CANONICAL, quats, trans)[0]


@pytest.fixture(scope="module")
def setup():
    content = features.encode(_walkish(120, 1.0, 25, 15, 0, 1.2), FPS)
    exemplars = [features.encode(_walkish(n, 0.7, 12, 3, 25, 0.6), FPS) for n in (100, 140)]
    frames = np.concatenate([content, *exemplars])
    mean, std = frames.mean(0).astype(np.float32), np.maximum(frames.std(0), 1e-3).astype(np.float32)
    torch.manual_seed(0)
    net = RefineNet(RefineConfig(channels=(16, 16), dropout=0.5)).train()  # train mode: must be switched off
    return net, mean, std, content, exemplars


def test_gram_matrix_values() -> None:
    acts = torch.arange(24, dtype=torch.float32).reshape(2, 3, 4)
    g = baselines.gram_matrix(acts)
    a = acts.numpy()
    np.testing.assert_allclose(g.numpy(), np.einsum("bct,bdt->bcd", a, a) / 4, rtol=1e-6)
    assert [x.shape for x in baselines.gram_matrix([acts, acts[:, :2]])] == [(2, 3, 3), (2, 2, 2)]


def test_gram_style_distance(setup) -> None:
    net, mean, std, content, exemplars = setup
    d_self = baselines.gram_style_distance(net, mean, std, exemplars[0], exemplars[:1])
    d_other = baselines.gram_style_distance(net, mean, std, exemplars[1], exemplars[:1])
    d_content = baselines.gram_style_distance(net, mean, std, content, exemplars)
    assert d_self == pytest.approx(0.0, abs=1e-6)
    assert d_other < 0.5 * d_content  # another clip of the same style is closer than the content clip
    assert net.training  # mode restored


def test_gram_stylize_moves_towards_the_style(setup) -> None:
    net, mean, std, content, exemplars = setup
    history: list[float] = []
    out = baselines.gram_stylize(net, mean, std, content, exemplars, FPS, iterations=80, seed=3, history=history)
    assert out.shape == content.shape and out.dtype == np.float64
    before = baselines.gram_style_distance(net, mean, std, content, exemplars)
    after = baselines.gram_style_distance(net, mean, std, out, exemplars)
    assert after < 0.6 * before
    # style term falls "monotonically-ish": each quarter's mean below the previous one's
    quarters = np.array(history).reshape(4, -1).mean(axis=1)
    assert np.all(np.diff(quarters) < 0) and history[-1] < 0.4 * history[0]
    # constraints: bone lengths near canonical, the root path kept
    pos = features.decode(out, FPS)
    bone_error = np.abs(features.bone_lengths(pos) - CANONICAL.bone_lengths()[1:])
    assert bone_error.max() < 0.03 and bone_error.mean() < 0.005
    traj_in, traj_out = features.root_trajectory(content, FPS), features.root_trajectory(out, FPS)
    assert np.abs(traj_out[:, :2] - traj_in[:, :2]).max() < 0.1 * traj_in[-1, 1]  # < 10 % of the 2.4 m path
    assert net.training and all(p.requires_grad for p in net.parameters())  # the net is left as it was

    again = baselines.gram_stylize(net, mean, std, content, exemplars, FPS, iterations=80, seed=3)
    np.testing.assert_array_equal(out, again)
    noisy = [baselines.gram_stylize(net, mean, std, content, exemplars, FPS, iterations=5, seed=s, init_noise=0.1)
             for s in (1, 1, 2)]  # fmt: skip
    np.testing.assert_array_equal(noisy[0], noisy[1])
    assert np.abs(noisy[0] - noisy[2]).max() > 1e-3


def test_gram_stylize_content_weight_and_errors(setup) -> None:
    net, mean, std, content, exemplars = setup
    held = baselines.gram_stylize(net, mean, std, content, exemplars, FPS, iterations=40, style_weight=0.0)
    free = baselines.gram_stylize(net, mean, std, content, exemplars, FPS, iterations=40)
    assert np.abs(held - content).max() < 0.2 * np.abs(free - content).max()  # no style pull: stays put
    with pytest.raises(ValueError, match="unknown constraint"):
        baselines.gram_stylize(net, mean, std, content, exemplars, FPS, iterations=1, constraint_weights={"feet": 1})
    with pytest.raises(ValueError, match="at least one style exemplar"):
        baselines.gram_stylize(net, mean, std, content, [], FPS, iterations=1)
