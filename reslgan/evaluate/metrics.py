"""Evaluation metrics: pure numpy functions on features (T, 66) / positions (T, 21, 3) and a frame rate.

Content metrics compare a stylised clip with the neutral clip it came from (style transfer must keep
the path, the speed and the timing); physical metrics (bone lengths, foot skating, jitter) look at one clip;
style metrics compare a clip's key-joint spectra with the target style's exemplars, and two sets of
classifier features by their Fréchet distance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy import linalg

from reslgan.data import features as feat
from reslgan.data.features import N_FEATURES, N_POSE, ROOT
from reslgan.data.windows import window_starts
from reslgan.mocap.skeleton import CANONICAL

#: Joints whose motion carries each style (the paper: shoulders and hands for tired, forearms and hands for
#: zombie). Styles not listed use ``DEFAULT_KEY_JOINTS``. A config ``key_joints`` table overrides this one.
KEY_JOINTS: dict[str, tuple[str, ...]] = {
    "tired": ("LeftArm", "RightArm", "LeftHand", "RightHand"),
    "zombie": ("LeftForeArm", "RightForeArm", "LeftHand", "RightHand"),
}
DEFAULT_KEY_JOINTS: tuple[str, ...] = ("LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm", "RightHand")

#: Frequency grid of the spectra (Hz): style lives in the slow, large movements; above ~10 Hz is mocap noise.
SPECTRUM_MAX_HZ = 10.0
SPECTRUM_BINS = 81


def _check_features(*arrays: np.ndarray) -> None:
    shape = None
    for a in arrays:
        if a.ndim != 2 or a.shape[1] != N_FEATURES:
            raise ValueError(f"features must be (T, {N_FEATURES}), got {a.shape}")
        if shape is not None and a.shape != shape:
            raise ValueError(f"compared clips must have the same shape, got {shape} and {a.shape}")
        shape = a.shape


def local_positions(features: np.ndarray) -> np.ndarray:
    """The root-relative, facing-normalised joint positions (T, 21, 3) stored in the features."""
    features = np.asarray(features, dtype=np.float64)
    return features[:, :N_POSE].reshape(-1, feat.N_JOINTS, 3)


def trajectory_errors(
    reference: np.ndarray, output: np.ndarray, fps: float, window_s: float = 4.0
) -> tuple[float, float]:
    """How far the output's root path strays from the reference's: (mean distance, end-point displacement), metres.

    On world positions (T, 21, 3), the root being the floor projection of Hips. The clip is cut into
    ``window_s`` windows (``reslgan.data.windows``; the whole clip if shorter); in each, both paths are taken
    relative to their own position at the window's first frame, and the distance between them is averaged
    over the window (mean distance) and read at its last frame (end-point displacement: how far off the
    input's destination the output ends after ``window_s`` seconds). Both are means over the windows.
    """
    ref, out = _root_xz(reference), _root_xz(output)
    if ref.shape != out.shape:
        raise ValueError(f"compared clips must have the same shape, got {ref.shape} and {out.shape}")
    w = max(2, int(round(window_s * fps)))
    starts = window_starts(len(ref), w, w, whole_if_short=True)
    w = min(w, len(ref))
    idx = starts[:, None] + np.arange(w)[None]
    gap = np.linalg.norm((out[idx] - out[starts, None]) - (ref[idx] - ref[starts, None]), axis=-1)  # (n, w)
    return float(gap.mean()), float(gap[:, -1].mean())


def _root_xz(positions: np.ndarray) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (len(CANONICAL), 3):
        raise ValueError(f"positions must be (T, {len(CANONICAL)}, 3), got {p.shape}")
    return p[:, feat.HIPS][:, [0, 2]]


def jitter(positions: np.ndarray, fps: float) -> float:
    """Mean joint acceleration (m/s^2): ``|p[t+1] - 2 p[t] + p[t-1]| * fps^2`` over joints and frames.

    Real walks have 4-8 m/s^2 at 60 fps; frame-to-frame noise of 1 mm on every joint alone adds ~7.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.shape[0] < 3:
        return 0.0
    return float(np.linalg.norm(p[2:] - 2.0 * p[1:-1] + p[:-2], axis=-1).mean() * fps**2)


def root_velocity_error(reference: np.ndarray, output: np.ndarray) -> dict[str, float]:
    """Mean absolute error of the root's turning (rad/s), forward and sideways (m/s) velocities."""
    reference, output = np.asarray(reference, np.float64), np.asarray(output, np.float64)
    _check_features(reference, output)
    diff = np.abs(reference[:, ROOT] - output[:, ROOT]).mean(axis=0)
    return {"turning": float(diff[0]), "forward": float(diff[1]), "sideways": float(diff[2])}


def joint_velocity_error(reference: np.ndarray, output: np.ndarray, fps: float) -> float:
    """Mean norm (m/s) of the difference between the two clips' local joint velocities."""
    reference, output = np.asarray(reference, np.float64), np.asarray(output, np.float64)
    _check_features(reference, output)
    if reference.shape[0] < 2:
        return 0.0
    va = np.diff(local_positions(reference), axis=0) * fps
    vb = np.diff(local_positions(output), axis=0) * fps
    return float(np.linalg.norm(va - vb, axis=-1).mean())


def content_errors(reference: np.ndarray, output: np.ndarray, fps: float, window_s: float = 4.0) -> dict[str, float]:
    """All content-preservation metrics of ``output`` against its input ``reference``, world positions (T, 21, 3)."""
    ref_f, out_f = feat.encode(reference, fps), feat.encode(output, fps)
    vel = root_velocity_error(ref_f, out_f)
    traj, end = trajectory_errors(reference, output, fps, window_s)
    return {
        "traj_err_m": traj,
        "traj_end_err_m": end,
        "turn_vel_err": vel["turning"],
        "fwd_vel_err": vel["forward"],
        "side_vel_err": vel["sideways"],
        "joint_vel_err": joint_velocity_error(ref_f, out_f, fps),
    }


def bone_length_error(positions: np.ndarray) -> tuple[float, float]:
    """(max, mean) absolute difference (metres) of the 20 bones' lengths from the canonical ones."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[1:] != (len(CANONICAL), 3):
        raise ValueError(f"positions must be (T, {len(CANONICAL)}, 3), got {positions.shape}")
    diff = np.abs(feat.bone_lengths(positions) - CANONICAL.bone_lengths()[None, 1:])
    if diff.size == 0:
        return 0.0, 0.0
    return float(diff.max()), float(diff.mean())


def skating(
    positions: np.ndarray, fps: float, height_m: float = 0.05, speed_mps: float = 0.5, floor: float | None = None
) -> tuple[float, float]:
    """Foot skating (share of frames where a foot slides while in contact, mean sliding speed m/s).

    The definitions are those of ``reslgan.data.features.skating`` (contact: below ``height_m`` in two
    consecutive frames; skating: in contact and faster than ``speed_mps`` horizontally). ``floor``
    defaults to the clip's own toe rest height (see there). The speed is NaN without any contact.
    """
    p = np.asarray(positions, dtype=np.float64)
    ratio, speed = feat.skating(p, fps, height_m=height_m, speed_mps=speed_mps, floor=floor)
    return float(ratio), float(speed)


def contacts_kept(reference: np.ndarray, output: np.ndarray, fps: float) -> float:
    """Share of the input's planted-foot frames where the output's foot is planted too (``features.contacts_kept``,
    the number ``reslgan stylize`` prints)."""
    return feat.contacts_kept(reference, output, fps)


def key_joints(style: str, table: Mapping[str, Sequence[str]] | None = None) -> tuple[int, ...]:
    """Canonical indices of the joints whose spectra characterise ``style`` (config table, then defaults)."""
    names = None
    if table is not None:
        names = table.get(style) or table.get("default")
    if names is None:
        names = KEY_JOINTS.get(style, DEFAULT_KEY_JOINTS)
    return tuple(CANONICAL.index(str(n)) for n in names)


def frequency_grid(max_hz: float = SPECTRUM_MAX_HZ, n_bins: int = SPECTRUM_BINS) -> np.ndarray:
    """The common frequency axis (Hz) every spectrum is interpolated onto, so clip lengths can differ."""
    return np.linspace(0.0, max_hz, n_bins)


def joint_spectrum(
    features: np.ndarray,
    fps: float,
    joints: Sequence[int],
    max_hz: float = SPECTRUM_MAX_HZ,
    n_bins: int = SPECTRUM_BINS,
) -> np.ndarray:
    """Fourier magnitude (n_bins, len(joints)) of the joints' local positions on ``frequency_grid``.

    Per joint and axis: mean removed, ``|rfft| / T`` (so a sine of amplitude A peaks at A / 2 whatever
    the length), averaged over x, y, z, then linearly interpolated onto the common grid.
    """
    local = local_positions(features)[:, list(joints)]
    n = local.shape[0]
    if n < 2:
        return np.zeros((n_bins, len(joints)))
    centred = local - local.mean(axis=0, keepdims=True)
    mag = np.abs(np.fft.rfft(centred, axis=0)) / n  # (F, J, 3)
    mag = mag.mean(axis=-1)
    freqs = np.fft.rfftfreq(n, d=1.0 / fps)
    grid = frequency_grid(max_hz, n_bins)
    return np.stack([np.interp(grid, freqs, mag[:, j], right=0.0) for j in range(mag.shape[1])], axis=1)


def mean_spectrum(
    clips: Sequence[np.ndarray],
    fps: float,
    joints: Sequence[int],
    max_hz: float = SPECTRUM_MAX_HZ,
    n_bins: int = SPECTRUM_BINS,
) -> np.ndarray:
    """Average ``joint_spectrum`` over exemplar clips or windows (each (T_i, 66))."""
    if len(clips) == 0:
        raise ValueError("mean_spectrum needs at least one exemplar")
    return np.mean([joint_spectrum(c, fps, joints, max_hz, n_bins) for c in clips], axis=0)


def spectral_distance(spectrum: np.ndarray, reference: np.ndarray) -> float:
    """L1 distance between two spectra on the same grid, averaged over bins and joints (metres)."""
    spectrum, reference = np.asarray(spectrum), np.asarray(reference)
    if spectrum.shape != reference.shape:
        raise ValueError(f"spectra must share a grid, got {spectrum.shape} and {reference.shape}")
    return float(np.abs(spectrum - reference).mean())


def share_and_cosine(part: np.ndarray, full: np.ndarray) -> tuple[float, float]:
    """``part`` projected on ``full`` (1.0: all of it) and the cosine of the two, flattened; NaN when ``full`` is
    zero: how much of a change (a style's posture, a control's part) an output carries, and in which direction."""
    full = np.asarray(full, np.float64).ravel()
    part = np.asarray(part, np.float64).ravel()
    norm = float(full @ full)
    if norm <= 1e-12:
        return np.nan, np.nan
    dot = float(part @ full)
    return dot / norm, dot / max(np.sqrt(norm * float(part @ part)), 1e-12)


def frechet_distance(a: np.ndarray, b: np.ndarray, eps: float = 1e-6) -> float:
    """Fréchet distance between Gaussians fitted to two feature sets (N, D) and (M, D) (the FID formula).

    ``|mu_a - mu_b|^2 + Tr(S_a + S_b - 2 sqrt(S_a S_b))``; when the product's square root is not finite
    (singular covariances, e.g. fewer samples than dimensions) ``eps`` is added to both diagonals.
    Needs at least two samples in each set (NaN otherwise).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"feature sets must be (N, D) and (M, D), got {a.shape} and {b.shape}")
    if a.shape[0] < 2 or b.shape[0] < 2:
        return float("nan")
    mu_a, mu_b = a.mean(axis=0), b.mean(axis=0)
    s_a = np.atleast_2d(np.cov(a, rowvar=False))
    s_b = np.atleast_2d(np.cov(b, rowvar=False))
    covmean = linalg.sqrtm(s_a @ s_b)
    if not np.all(np.isfinite(covmean)):
        offset = np.eye(s_a.shape[0]) * eps
        covmean = linalg.sqrtm((s_a + offset) @ (s_b + offset))
    covmean = np.real(covmean)
    diff = mu_a - mu_b
    value = float(diff @ diff + np.trace(s_a) + np.trace(s_b) - 2.0 * np.trace(covmean))
    return max(value, 0.0)
