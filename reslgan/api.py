"""The Python API: what ``reslgan stylize`` does, for scripts and tools (an add-on, a game loop, a notebook).

``reslgan.stylize`` is the CLI's single-file path with the same options and defaults (one path per job: both
call ``reslgan.inference.stylize``); ``reslgan.stylize_motion`` takes and returns a ``Motion`` for tools that
already hold one. Importing ``reslgan`` stays cheap: the model and numpy code load on the first call.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from reslgan.inference.engine import TrainedModel
    from reslgan.inference.stylize import StylizeReport
    from reslgan.mocap.motion import Motion



def load_model(path: str | os.PathLike | None = None) -> TrainedModel:
    """A trained model file (``.npz``), loaded once to stylise many clips; None: the model bundled with reslgan."""
    from reslgan.inference.stylize import load_model as load

    return load(path)


def _model(model: TrainedModel | str | os.PathLike | None) -> TrainedModel:
    from reslgan.inference.engine import TrainedModel

    return model if isinstance(model, TrainedModel) else load_model(model)


def stylize(
    input_path: str | os.PathLike, style: str, output_path: str | os.PathLike, *,
    model: TrainedModel | str | os.PathLike | None = None, skeleton: str | os.PathLike = "auto", rig: str = "own",
    fps: float | None = None, fps_in: float | None = None, fix_feet: bool = True, strength: float = 1.0,
    pace: str | float = "keep", posture: str = "drop", preview: str | os.PathLike | None = None,
    posture_strength: float | None = None, dynamics_strength: float | None = None, parts: str | None = None,
) -> StylizeReport:  # fmt: skip
    """Stylise the BVH file ``input_path`` into ``style`` and write ``output_path`` (atomically), exactly as
    ``reslgan stylize --style STYLE IN -o OUT`` does, with the same options and defaults (see its ``--help``):
    ``model`` a model file, a loaded model (``load_model``) or None for the bundled one; ``rig`` ``own`` (the
    input's skeleton) or ``canonical``. Returns the report the CLI prints (``.summary()``): output path, frames,
    frame rate, the foot-contact and skating figures. Raises BVHError / RetargetError (both ValueError) naming
    the file and line, ValueError for an unknown style or option."""
    from reslgan.inference.engine import TrainedModel
    from reslgan.inference.options import StylizeOptions
    from reslgan.inference.stylize import stylize_file

    options = StylizeOptions(fix_feet=fix_feet, strength=strength, pace=pace, posture=posture, rig=rig,
                             skeleton=skeleton, fps=fps, fps_in=fps_in, posture_strength=posture_strength,
                             dynamics_strength=dynamics_strength, parts=parts)  # fmt: skip
    loaded = model if isinstance(model, TrainedModel) else None
    return stylize_file(None if loaded is not None else model, style, input_path, output_path, options,
                        preview=preview, model=loaded)  # fmt: skip


def stylize_motion(
    motion: Motion, style: str, *, model: TrainedModel | str | os.PathLike | None = None,
    skeleton: str | os.PathLike = "auto", rig: str = "own", fps: float | None = None, fps_in: float | None = None,
    fix_feet: bool = True, strength: float = 1.0, pace: str | float = "keep", posture: str = "drop",
    posture_strength: float | None = None, dynamics_strength: float | None = None, parts: str | None = None,
) -> Motion:  # fmt: skip
    """``stylize`` for a clip in memory: the stylised ``Motion`` (on ``motion``'s own skeleton by default), the
    same motion ``stylize`` writes for that clip's file."""
    from reslgan.inference.options import StylizeOptions
    from reslgan.inference.stylize import stylize_motion as run

    options = StylizeOptions(fix_feet=fix_feet, strength=strength, pace=pace, posture=posture, rig=rig,
                             skeleton=skeleton, fps=fps, fps_in=fps_in, posture_strength=posture_strength,
                             dynamics_strength=dynamics_strength, parts=parts)  # fmt: skip
    return run(_model(model), motion, style, options)[0]
