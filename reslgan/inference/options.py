"""The choices of one stylization, checked once, where they are made.

The CLI, the Python API, the workflow, the evaluation and the Blender add-on each build one ``StylizeOptions``
and pass it down the file, batch, clip and stream paths, which take it as it is: a bad value fails when the
object is built, naming the option, before any file is read.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from reslgan.inference.output import check_strength
from reslgan.inference.pace import check_pace
from reslgan.inference.posture import check_posture

RIGS = ("own", "canonical")  # what an output is written on: the input's own skeleton (default) or the canonical one


def check_rig(rig: str) -> str:
    """``rig`` itself, or ValueError naming the choices."""
    if rig not in RIGS:
        raise ValueError(f"unknown rig {rig!r}: use {' or '.join(RIGS)}")
    return rig


@dataclass(frozen=True)
class StylizeOptions:
    """How to stylize (the CLI's flags of the same names; ``reslgan stylize --help`` says what each does).

    ``fix_feet``: pin the feet during the input's contacts; ``strength``: how much of the style's change, 0 to 2;
    ``pace``: ``keep``, ``style`` or a playback speed; ``posture``: ``drop`` or ``keep`` the performer's own;
    ``rig``: ``own`` or ``canonical``; ``skeleton``: ``auto``, a family, a joint-map file or dict; ``fps``: the
    output's frame rate (None: the input's on its own rig, the model's on the canonical one); ``fps_in``: the
    input's true capture rate when its Frame Time is wrong (None: the file's).
    """

    fix_feet: bool = True
    strength: float = 1.0
    pace: str | float = "keep"
    posture: str = "drop"
    rig: str = "own"
    skeleton: str | os.PathLike | dict = "auto"
    fps: float | None = None
    fps_in: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "strength", check_strength(self.strength))
        object.__setattr__(self, "pace", check_pace(self.pace))
        check_posture(self.posture)
        check_rig(self.rig)
        for name in ("fps", "fps_in"):
            value = getattr(self, name)
            if value is not None and not float(value) > 0:
                raise ValueError(f"{name} must be a positive frame rate, got {value!r}")


DEFAULT = StylizeOptions()
