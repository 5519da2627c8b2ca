"""Whether the style controls do what their flags say, measured on exported outputs.

Each control (``--posture-strength 0``, ``--dynamics-strength 0``, ``--parts upper``, ``--strength 0.5``,
``--mix``) stylizes the same inputs into every style through the CLI's path (``stylize.stylize_clip`` with a
``StylizeOptions``), and its output's change from the input is compared with the full model's, split the way the
controls split it (``inference.shape``): each joint's mean rotation change (posture) and the rest (dynamics), as
rotation vectors of the motion the control made, before the foot fix. ``posture_kept`` / ``dynamics_kept``
project the control's part on the full model's (1.0: all of it); ``fixed_dynamics_kept`` is the same share of the
exported motion, after the foot fix, whose re-solve of the legs to keep planted feet is motion of its own (the
promise comes first);
``legs_m`` is how far the legs move relative to the hips (mean over frames and leg joints), ``upper_kept`` the
upper body's whole change projected on the full model's; ``mix_read`` the share of a mix's windows the style
judge reads as one of the mixed styles.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from reslgan.data import features as feat
from reslgan.evaluate import metrics
from reslgan.inference import shape
from reslgan.inference.options import REGIONS, StylizeOptions
from reslgan.inference.stylize import StylizedClip
from reslgan.mocap.kinematics import inverse_kinematics
from reslgan.mocap.skeleton import CANONICAL_NAMES

#: The controls measured, by the flags a user gives; ``full`` is the model itself, what each is compared with.
CONTROLS: dict[str, dict] = {
    "full": {},
    "posture 0": {"posture_strength": 0.0},
    "dynamics 0": {"dynamics_strength": 0.0},
    "parts upper": {"parts": "upper"},
    "strength 0.5": {"strength": 0.5},
}
#: The mix measured (when the model knows both styles) and the styles a judge may read it as.
MIX = ("old", "tired")
CONTROL_COLUMNS = ("control", "n", "posture_kept", "dynamics_kept", "fixed_dynamics_kept", "legs_m", "upper_kept",
                   "mix_read")  # fmt: skip
#: The headline columns of the controls' goals (goals.yaml): control -> {headline column: this table's column}.
HEADLINE_OF = {
    "posture 0": {"posture0_posture": "posture_kept", "posture0_dynamics": "dynamics_kept"},
    "dynamics 0": {"dynamics0_dynamics": "dynamics_kept", "dynamics0_posture": "posture_kept"},
    "parts upper": {"upper_legs_m": "legs_m", "upper_kept": "upper_kept"},
    "strength 0.5": {"half_posture": "posture_kept"},
    "mix": {"mix_read": "mix_read"},
}
HEADLINE_CONTROL_COLUMNS = tuple(c for cols in HEADLINE_OF.values() for c in cols)

_LEGS = [CANONICAL_NAMES.index(j) for j in REGIONS["legs"] if j != "Hips"]
_UPPER = [CANONICAL_NAMES.index(j) for j in REGIONS["upper"]]


def kept(part: np.ndarray, full: np.ndarray) -> float:
    """``part`` projected on ``full`` (1.0: all of it; NaN when ``full`` is zero)."""
    return metrics.share_and_cosine(part, full)[0]


def legs_move_m(before: np.ndarray, after: np.ndarray) -> float:
    """Mean over frames and leg joints of how far a leg joint moved relative to the hips (m), positions (T, 21, 3)
    in the world (the facing frame turns with the shoulders, and would move legs that did not move)."""
    b, a = np.asarray(before, np.float64), np.asarray(after, np.float64)
    return float(np.linalg.norm((a[:, _LEGS] - a[:, :1]) - (b[:, _LEGS] - b[:, :1]), axis=-1).mean())


def control_rows(
    produce: Callable[[np.ndarray, str, StylizeOptions], StylizedClip], inputs: Sequence[np.ndarray],
    styles: Sequence[str], read_windows: Callable[[np.ndarray], np.ndarray], fps: float,
) -> list[dict]:  # fmt: skip
    """One row per control (``CONTROL_COLUMNS``) over ``inputs`` (canonical positions (T, 21, 3)) x ``styles``.

    ``produce(positions, style, options)``: one stylization as the CLI makes it; ``read_windows(features)``:
    the style judge's reading of each window of a clip (for the mix)."""
    rows = []
    encoded = [feat.encode(p, fps) for p in inputs]
    solved = [inverse_kinematics(np.asarray(p, np.float64))[0] for p in inputs]
    full: dict[tuple[int, str], tuple[np.ndarray, np.ndarray]] = {}
    for control, flags in CONTROLS.items():
        options = StylizeOptions(**flags)
        post, dyn, fixed, legs, upper = [], [], [], [], []
        for i, (positions, before) in enumerate(zip(inputs, encoded, strict=True)):
            for style in styles:
                clip = produce(positions, style, options)
                out = clip.final
                after = feat.encode(out, fps)
                if len(after) != len(before):
                    continue
                parts = shape.change_vectors(solved[i], inverse_kinematics(clip.projected)[0])
                exported = shape.change_vectors(solved[i], clip.quats)[1]
                if control == "full":
                    full[(i, style)] = after, parts, exported
                ref_after, ref_parts, ref_exported = full[(i, style)]
                post.append(kept(parts[0], ref_parts[0]))
                dyn.append(kept(parts[1], ref_parts[1]))
                fixed.append(kept(exported, ref_exported))
                legs.append(legs_move_m(positions, out))
                whole = (after - before)[:, : feat.N_POSE].reshape(len(after), -1, 3)[:, _UPPER]
                ref = (ref_after - before)[:, : feat.N_POSE].reshape(len(after), -1, 3)[:, _UPPER]
                upper.append(kept(whole, ref))
        rows.append({"control": control, "n": len(post), "posture_kept": _mean(post), "dynamics_kept": _mean(dyn),
                     "fixed_dynamics_kept": _mean(fixed), "legs_m": _mean(legs), "upper_kept": _mean(upper),
                     "mix_read": math.nan})  # fmt: skip
    if all(s in styles for s in MIX):
        mix = ",".join(f"{s}:{1.0 / len(MIX):g}" for s in MIX)
        reads = [read_windows(feat.encode(produce(p, mix, StylizeOptions()).final, fps)) for p in inputs]
        reads = np.concatenate([np.asarray(r).astype(str) for r in reads]) if reads else np.array([], str)
        rows.append({"control": "mix", "n": len(inputs), "posture_kept": math.nan, "dynamics_kept": math.nan,
                     "fixed_dynamics_kept": math.nan, "legs_m": math.nan, "upper_kept": math.nan,
                     "mix_read": float(np.isin(reads, MIX).mean()) if reads.size else math.nan})  # fmt: skip
    return rows


def headline_values(rows: Sequence[dict]) -> dict[str, float]:
    """The controls' headline columns (``HEADLINE_CONTROL_COLUMNS``) from ``control_rows``' rows."""
    by = {r["control"]: r for r in rows}
    out = dict.fromkeys(HEADLINE_CONTROL_COLUMNS, math.nan)
    for control, columns in HEADLINE_OF.items():
        if control in by:
            out.update({head: float(by[control][col]) for head, col in columns.items()})
    return out


def _mean(values: list[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan
