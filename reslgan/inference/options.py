"""The choices of one stylization, checked once, where they are made.

The CLI, the Python API, the workflow, the evaluation and the Blender add-on each build one ``StylizeOptions``
and pass it down the file, batch, clip and stream paths, which take it as it is: a bad value fails when the
object is built, naming the option, before any file is read.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from reslgan.inference.output import check_strength
from reslgan.inference.pace import check_pace
from reslgan.inference.posture import check_posture
from reslgan.mocap.skeleton import CANONICAL_NAMES

RIGS = ("own", "canonical")  # what an output is written on: the input's own skeleton (default) or the canonical one


#: Body regions of ``--parts``, on the canonical joints (the hips go with the legs: they carry them).
REGIONS: dict[str, tuple[str, ...]] = {
    "legs": ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
             "RightToeBase"),
    "spine": ("Spine", "Spine1", "Neck1", "Head"),
    "arms": ("LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex1", "RightArm", "RightForeArm", "RightHand",
             "RightHandIndex1"),
}  # fmt: skip
REGIONS["upper"] = REGIONS["spine"] + REGIONS["arms"]
REGIONS["lower"] = REGIONS["legs"]


def part_weights(parts: str) -> tuple[float, ...]:
    """Per canonical joint, how much of the style's change it gets, from ``--parts``: region names
    (``upper``, ``arms,spine``: those 1, the rest 0) or weights (``legs=0,arms=0.5``: those, the rest 1)."""
    items = [p.strip() for p in str(parts).split(",") if p.strip()]
    weighted = any("=" in p for p in items)
    if not items or (weighted and not all("=" in p for p in items)):
        raise ValueError(f"--parts {parts!r}: give regions ({', '.join(REGIONS)}) or REGION=WEIGHT pairs, not both")
    weights = dict.fromkeys(CANONICAL_NAMES, 1.0 if weighted else 0.0)
    for item in items:
        region, _, value = item.partition("=")
        if region.strip() not in REGIONS:
            raise ValueError(f"--parts: unknown region {region.strip()!r}; choose from {', '.join(REGIONS)}")
        try:
            w = float(value) if weighted else 1.0
        except ValueError:
            raise ValueError(f"--parts: {item!r} is not REGION=WEIGHT") from None
        if not 0.0 <= w <= 2.0:
            raise ValueError(f"--parts: the weight of {region.strip()!r} must be in [0, 2], got {w:g}")
        for joint in REGIONS[region.strip()]:
            weights[joint] = w
    return tuple(weights[j] for j in CANONICAL_NAMES)


@dataclass(frozen=True)
class StylizeOptions:
    """How to stylize (the CLI's flags of the same names; ``reslgan stylize --help`` says what each does).

    ``fix_feet``: pin the feet during the input's contacts; ``strength``: how much of the style's change, 0 to 2;
    ``posture_strength`` / ``dynamics_strength``: the same for the change's clip mean (posture) and the rest
    (dynamics) apart (None: ``strength``); ``parts``: the style on some body regions only (``part_weights``);
    ``pace``: ``keep``, ``style`` or a playback speed; ``posture``: ``drop`` or ``keep`` the performer's own;
    ``rig``: ``own`` or ``canonical``; ``skeleton``: ``auto``, a family, a joint-map file or dict; ``fps``: the
    output's frame rate (None: the input's on its own rig, the model's on the canonical one); ``fps_in``: the
    input's true capture rate when its Frame Time is wrong (None: the file's).
    """

    fix_feet: bool = True
    strength: float = 1.0
    posture_strength: float | None = None
    dynamics_strength: float | None = None
    parts: str | None = None
    pace: str | float = "keep"
    posture: str = "drop"
    rig: str = "own"
    skeleton: str | os.PathLike | dict = "auto"
    fps: float | None = None
    fps_in: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "strength", check_strength(self.strength))
        for name in ("posture_strength", "dynamics_strength"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_strength(getattr(self, name)))
        if self.parts is not None:
            part_weights(self.parts)
        object.__setattr__(self, "pace", check_pace(self.pace))
        check_posture(self.posture)
        if self.rig not in RIGS:
            raise ValueError(f"unknown rig {self.rig!r}: use {' or '.join(RIGS)}")
        for name in ("fps", "fps_in"):
            value = getattr(self, name)
            if value is not None and not float(value) > 0:
                raise ValueError(f"{name} must be a positive frame rate, got {value!r}")


    @property
    def shaped(self) -> bool:
        """Whether posture, dynamics or body parts get their own share of the change (else one ``strength``)."""
        return self.parts is not None or self.posture_share != self.dynamics_share

    @property
    def posture_share(self) -> float:
        """How much of the change's clip mean (posture) is applied: ``posture_strength``, else ``strength``."""
        return self.strength if self.posture_strength is None else self.posture_strength

    @property
    def dynamics_share(self) -> float:
        """How much of the rest of the change (dynamics) is applied: ``dynamics_strength``, else ``strength``."""
        return self.strength if self.dynamics_strength is None else self.dynamics_strength

    def joint_weights(self) -> np.ndarray:
        """(21,) weights of the canonical joints: ``parts``, else all 1."""
        return np.ones(len(CANONICAL_NAMES)) if self.parts is None else np.array(part_weights(self.parts))


DEFAULT = StylizeOptions()
