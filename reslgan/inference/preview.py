"""Side-by-side preview animation of an input motion and its stylised output (GIF, and MP4 with ffmpeg).

Rendering is a plain 2-D drawing of an oblique orthographic projection (a fixed camera 30 degrees
above the floor, looking diagonally), so it reads like a 3-D view while drawing only line
collections: matplotlib's 3-D axes would be several times slower per frame. The camera follows each
skeleton's root over a floor grid; left limbs are blue, right limbs red. Frames are subsampled to
``preview_fps`` and at most ``max_seconds`` so a preview of a long clip still takes seconds.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from reslgan.common.atomic import atomic_output
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_PARENTS

_LEFT_COLOUR, _RIGHT_COLOUR, _CENTRE_COLOUR = "#1f77b4", "#d62728", "#333333"


def _bone_colours() -> list[str]:
    colours = []
    for j in range(1, len(CANONICAL_PARENTS)):
        name = CANONICAL.names[j]
        colours.append(_LEFT_COLOUR if "Left" in name else _RIGHT_COLOUR if "Right" in name else _CENTRE_COLOUR)
    return colours


def _palette_image():
    """A fixed GIF palette: white, the bone and floor colours, and their blends with white (antialiasing).

    Quantising every frame to it is ~50x faster than Pillow's adaptive per-frame palette and keeps the
    colours identical from frame to frame.
    """
    from PIL import Image

    bases = [(187, 187, 187), (31, 119, 180), (214, 39, 40), (51, 51, 51), (0, 0, 0)]
    colours = [255, 255, 255]
    for base in bases:
        for a in (0.2, 0.4, 0.6, 0.8, 1.0):
            colours += [int(round(255 * (1 - a) + c * a)) for c in base]
    image = Image.new("P", (1, 1))
    image.putpalette(colours)
    return image


def _palette_writer(fps: float):
    """A matplotlib PillowWriter that maps each grabbed frame to the fixed palette (no dithering)."""
    from matplotlib.animation import PillowWriter
    from PIL import Image

    palette = _palette_image()

    class PaletteWriter(PillowWriter):
        def grab_frame(self, **savefig_kwargs) -> None:
            super().grab_frame(**savefig_kwargs)
            frames = getattr(self, "_frames", None)  # PillowWriter keeps the grabbed RGBA images here
            if frames:
                frames[-1] = frames[-1].convert("RGB").quantize(palette=palette, dither=Image.Dither.NONE)

    return PaletteWriter(fps=fps)


def _camera(azimuth_deg: float = 35.0, elevation_deg: float = 20.0) -> np.ndarray:
    """(2, 3) projection: rows are the screen right and up axes of an orthographic camera (Y up)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    forward = np.array([-np.sin(az) * np.cos(el), -np.sin(el), -np.cos(az) * np.cos(el)])  # camera looks along
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return np.stack([right, up])


def _frame_indices(n_frames: int, fps: float, preview_fps: float, max_seconds: float) -> np.ndarray:
    step = max(1, int(round(fps / preview_fps)))
    frames = np.arange(0, n_frames, step)
    keep = max(1, int(max_seconds * fps / step))
    return frames[:keep]


def preview_targets(path: str | os.PathLike, mp4: bool | None = None) -> list[Path]:
    """The files ``write_preview`` will write for ``path`` (see there); ValueError naming the path if it cannot.

    Cheap, so callers check a preview path before doing the work the preview is for.
    """
    import importlib.util

    path = Path(path)
    has_ffmpeg = shutil.which("ffmpeg") is not None
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: preview must end in .gif or .mp4")
    if importlib.util.find_spec("matplotlib") is None:  # the inference install (numpy only) draws nothing
        raise ValueError(f"{path}: a preview needs matplotlib, which this install lacks: pip install matplotlib "
                         "(or pip install 'reslgan[train]'), or leave --preview out")  # fmt: skip
    if suffix == ".mp4" and not has_ffmpeg:
        raise ValueError(f"{path}: writing an MP4 preview needs ffmpeg on PATH (write a .gif instead)")
    targets = [path]
    if suffix == ".gif" and (has_ffmpeg if mp4 is None else mp4):
        if not has_ffmpeg:
            raise ValueError(f"{path.with_suffix('.mp4')}: writing an MP4 preview needs ffmpeg on PATH")
        targets.append(path.with_suffix(".mp4"))
    return targets


def write_preview(
    positions_in: np.ndarray,
    positions_out: np.ndarray,
    fps: float,
    path: str | os.PathLike,
    title: str = "",
    *,
    preview_fps: float = 15.0,
    max_seconds: float = 10.0,
    mp4: bool | None = None,
    dpi: int = 80,
) -> list[Path]:
    """Write a side-by-side (input | output) skeleton animation; returns the paths written.

    ``path`` ending in ``.gif`` writes a GIF (Pillow) and, when ffmpeg is on PATH (or ``mp4`` is
    True), an MP4 beside it; ``.mp4`` writes only the MP4 and needs ffmpeg. Each file is written under
    a temporary name and renamed. Positions are (T, 21, 3) metres, Y up.
    """
    from matplotlib.animation import FFMpegWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    path = Path(path)
    positions_in = np.asarray(positions_in, dtype=np.float64)
    positions_out = np.asarray(positions_out, dtype=np.float64)
    for name, p in (("input", positions_in), ("output", positions_out)):
        if p.ndim != 3 or p.shape[1:] != (len(CANONICAL_PARENTS), 3) or len(p) == 0:
            raise ValueError(f"{name} positions must be (T, {len(CANONICAL_PARENTS)}, 3) with T > 0, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"{name} positions contain NaN or infinity; cannot draw a preview")
    targets = preview_targets(path, mp4)
    path.parent.mkdir(parents=True, exist_ok=True)

    n = min(len(positions_in), len(positions_out))
    frames = _frame_indices(n, fps, preview_fps, max_seconds)
    shown_fps = fps / max(1, int(round(fps / preview_fps)))
    proj = _camera()
    parents = CANONICAL_PARENTS
    colours = _bone_colours()
    half = 0.95  # half-width of the view in metres (the canonical skeleton is ~1.45 m tall)
    grid = np.arange(-3.0, 3.01, 0.5)

    fig = Figure(figsize=(7.2, 4.2), dpi=dpi)
    FigureCanvasAgg(fig)
    if title:
        fig.suptitle(title, fontsize=10)
    panels = []
    for k, (label, p) in enumerate((("input", positions_in), ("output", positions_out))):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.set_aspect("equal")
        ax.set_xlim(-half, half)
        ax.set_ylim(-0.5, 1.6)
        ax.set_axis_off()
        ax.set_title(label, fontsize=9)
        floor = LineCollection([], colors="#bbbbbb", linewidths=0.6)
        bones = LineCollection([], colors=colours, linewidths=2.2, capstyle="round")
        ax.add_collection(floor)
        ax.add_collection(bones)
        panels.append((p, floor, bones))
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.88 if title else 0.93, wspace=0.02)

    def draw(t: int) -> None:
        for p, floor, bones in panels:
            centre = np.array([p[t, 0, 0], 0.0, p[t, 0, 2]])
            # Floor grid lines snapped to world coordinates so they scroll as the root moves.
            gx = np.round(centre[0] / 0.5) * 0.5 + grid
            gz = np.round(centre[2] / 0.5) * 0.5 + grid
            lines = [np.array([[x, 0.0, gz[0]], [x, 0.0, gz[-1]]]) for x in gx]
            lines += [np.array([[gx[0], 0.0, z], [gx[-1], 0.0, z]]) for z in gz]
            floor.set_segments([(seg - centre) @ proj.T for seg in lines])
            screen = (p[t] - centre) @ proj.T
            bones.set_segments(np.stack([screen[parents[1:]], screen[1:]], axis=1))

    written = []
    for target in targets:
        writer = FFMpegWriter(fps=shown_fps) if target.suffix.lower() == ".mp4" else _palette_writer(shown_fps)
        with atomic_output(target) as tmp, writer.saving(fig, str(tmp), dpi):
            for t in frames:
                draw(int(t))
                writer.grab_frame()
        written.append(target)
    return written
