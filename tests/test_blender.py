"""Blender's own BVH importer reads our stylized BVH with every joint where our FK puts it (within 1 mm).

The BVH files are written exactly as ``reslgan stylize`` exports: on the canonical 21-joint skeleton
(``bvh.write(positions_to_motion(...))``: metres, Euler ZYX, 6 channels on Hips), and on the input's own rig
(the default: six real rigs and a Mixamo rig with fingers, errors scaled to a 0.9 m leg). A Python with
Blender's ``bpy`` module imports each one with ``bpy.ops.import_anim.bvh`` (its default options, spelled out), steps
through every frame and writes the world position of every pose bone's head (= the BVH joint) to JSON;
the test maps Blender's Z-up axes back to ours and compares with
``kinematics.motion_positions(bvh.read(file))``.

``reslgan stylize`` also runs in that interpreter, as it would inside Blender: NumPy 1.x (bpy's pin), no torch,
no scipy, reslgan installed with its base dependencies only (numpy, PyYAML), and writes the same BVH as here.

Blender runs in a subprocess, in its own interpreter: ``bpy`` wheels pin ``numpy<2`` (their C module
is built against NumPy 1.x and warns, "may crash", under NumPy 2), so ``make test-blender`` puts
``bpy`` into a separate venv (``.venv/blender``) instead of downgrading the project's NumPy. The
interpreter is, in this order: ``$RESLGAN_BPY_PYTHON``; ``.venv/blender/bin/python`` when it has
``bpy``; this interpreter when it has ``bpy`` (``pip install -e '.[blender]'``). With none the whole
module is skipped with a reason, without importing ``bpy``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reslgan.mocap import bvh
from reslgan.mocap.kinematics import forward_kinematics, motion_positions, positions_to_motion
from reslgan.mocap.skeleton import CANONICAL

REPO = Path(__file__).resolve().parents[1]
FPS = 60.0
TOLERANCE_M = 1e-3  # the bound: every joint, every frame within 1 mm


def _bpy_python() -> str | None:
    """The interpreter to run Blender in (see the module docstring), or None; never imports bpy here."""
    explicit = os.environ.get("RESLGAN_BPY_PYTHON")
    if explicit:
        return explicit  # set on purpose (make test-blender): a broken one must fail, not skip
    local = REPO / ".venv" / "blender" / "bin" / "python"
    if local.exists() and any(local.parent.parent.glob("lib/python3*/site-packages/bpy/__init__*")):
        return str(local)
    if importlib.util.find_spec("bpy") is not None:
        return sys.executable
    return None


BPY_PYTHON = _bpy_python()

pytestmark = [
    pytest.mark.blender,
    pytest.mark.skipif(
        BPY_PYTHON is None,
        reason="Blender's bpy module is not installed: run `make test-blender` (bpy in .venv/blender) "
        "or `pip install -e '.[blender]'` (pins numpy<2), or set RESLGAN_BPY_PYTHON to a Python with bpy",
    ),
]

# Runs inside the bpy interpreter (stdlib + bpy only). argv: BVH path, JSON output path.
BLENDER_SCRIPT = r"""
import json
import sys

import bpy

bvh_path, out_path = sys.argv[-2:]
bpy.ops.wm.read_factory_settings(use_empty=True)
options = dict(
    global_scale=1.0, frame_start=1, use_fps_scale=False, update_scene_fps=False,
    update_scene_duration=False, use_cyclic=False, rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y",
)  # the importer's defaults
result = bpy.ops.import_anim.bvh(filepath=bvh_path, **options)
scene = bpy.context.scene
(obj,) = [o for o in scene.objects if o.type == "ARMATURE"]
action = obj.animation_data.action
first, last = (int(round(f)) for f in action.frame_range)
heads = []
for frame in range(first, last + 1):
    scene.frame_set(frame)
    heads.append([list(obj.matrix_world @ pbone.head) for pbone in obj.pose.bones])
with open(out_path, "w") as fh:
    json.dump({
        "result": sorted(result), "blender": bpy.app.version_string, "options": options,
        "frame_range": [first, last], "names": [pbone.name for pbone in obj.pose.bones],
        "rotation_modes": sorted({pbone.rotation_mode for pbone in obj.pose.bones}), "heads": heads,
    }, fh)
"""


def blender_joint_positions(path: Path, tmp_path: Path) -> tuple[np.ndarray, dict]:
    """Joint positions (T, J, 3) that Blender's importer gives ``path``, in our axes (Y up), and the JSON."""
    script = tmp_path / "blender_import.py"
    script.write_text(BLENDER_SCRIPT)
    out = tmp_path / f"{path.stem}.blender.json"
    proc = subprocess.run(
        [BPY_PYTHON, str(script), str(path), str(out)], capture_output=True, text=True, timeout=600, check=False
    )
    assert proc.returncode == 0 and out.is_file(), f"Blender run failed ({proc.returncode}):\n{proc.stderr[-4000:]}"
    data = json.loads(out.read_text())
    heads = np.array(data["heads"], dtype=np.float64)
    # The importer maps BVH axes (forward -Z, up Y) to Blender's (forward Y, up Z): (x, y, z) -> (x, -z, y).
    ours = np.stack([heads[..., 0], heads[..., 2], -heads[..., 1]], axis=-1)
    return ours, data


def check_against_blender(path: Path, tmp_path: Path, metres_per_unit: float = 1.0) -> float:
    """Import ``path`` in Blender and compare every joint of every frame with our FK; returns the max error in
    metres (file units times ``metres_per_unit``: for a user's rig, the scale that gives it a 0.9 m leg)."""
    motion = bvh.read(path)
    names = motion.skeleton.names
    ours = motion_positions(motion)
    theirs, data = blender_joint_positions(path, tmp_path)
    assert data["result"] == ["FINISHED"]
    assert tuple(data["names"]) == names
    assert data["rotation_modes"] == sorted(set(motion.rotation_orders))  # NATIVE: the file's channel orders
    assert data["frame_range"] == [1, motion.n_frames]  # frame k of the file is Blender frame k + 1
    assert theirs.shape == ours.shape
    err = np.linalg.norm(theirs - ours, axis=-1) * metres_per_unit
    worst = np.unravel_index(np.argmax(err), err.shape)
    print(
        f"{path.name}: Blender {data['blender']}, {motion.n_frames} frames, {len(names)} joints, max joint error "
        f"{err.max() * 1e3:.5f} mm (frame {worst[0]}, {names[worst[1]]}), mean {err.mean() * 1e3:.5f} mm"
    )
    assert err.max() < TOLERANCE_M, f"{names[worst[1]]} at frame {worst[0]} is {err.max() * 1e3:.3f} mm from our FK"
    # The comparison is not vacuous: the same check one frame off, or in Blender's own axes, fails by far.
    assert np.linalg.norm(theirs[1:] - ours[:-1], axis=-1).max() * metres_per_unit > 10 * TOLERANCE_M
    assert np.linalg.norm(np.asarray(data["heads"]) - ours, axis=-1).max() * metres_per_unit > 100 * TOLERANCE_M
    return float(err.max())


def write_stylized(positions: np.ndarray, path: Path) -> Path:
    """Write positions the way ``stylize`` exports them: IK onto CANONICAL, Euler ZYX BVH."""
    bvh.write(positions_to_motion(positions, FPS, source=path.name), path)
    return path


def wild_positions(frames: int = 150, seed: int = 7) -> np.ndarray:
    """FK positions of CANONICAL with large, smooth rotations on every joint and a travelling, turning root.

    Each joint turns about its own random axis by up to 110-170 degrees (plus a second, faster
    component), the root yaws through 1.5 turns; so the IK's Euler ZYX angles wrap and pass near
    gimbal lock (Y rotation near +-90 degrees).
    """
    rng = np.random.default_rng(seed)
    n = len(CANONICAL)
    t = np.arange(frames) / FPS
    axes = rng.normal(size=(2, n, 3))
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    amp = np.radians(rng.uniform(110.0, 170.0, size=n))
    freq, phase = rng.uniform(0.3, 1.2, size=n), rng.uniform(0.0, 2.0 * np.pi, size=n)
    angle = amp * np.sin(2.0 * np.pi * freq * t[:, None] + phase)  # (T, J)
    wobble = np.radians(40.0) * np.sin(2.0 * np.pi * 2.5 * freq * t[:, None])
    rotvec = angle[..., None] * axes[0] + wobble[..., None] * axes[1]
    quats = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_quat().reshape(frames, n, 4)
    yaw = Rotation.from_euler("y", 3.0 * np.pi * t[:, None] / t[-1]).as_quat()  # 1.5 turns over the clip
    root = Rotation.from_quat(yaw) * Rotation.from_quat(quats[:, 0])
    quats[:, 0] = root.as_quat()
    translations = np.broadcast_to(CANONICAL.offsets, (frames, n, 3)).copy()
    translations[:, 0] = np.stack([2.0 * np.sin(t), 0.95 + 0.2 * np.sin(3.0 * t), 3.0 * t], axis=-1)
    return forward_kinematics(CANONICAL, quats, translations)[0]


def test_wild_rotations_on_every_joint(tmp_path: Path) -> None:
    path = write_stylized(wild_positions(), tmp_path / "wild.bvh")
    euler = bvh.read(path).euler
    assert np.abs(euler).max() > 170.0  # angles wrap
    assert np.abs(euler[:, :, 1]).max() > 80.0  # ZYX's middle (Y) angle near gimbal lock
    assert check_against_blender(path, tmp_path) < TOLERANCE_M


def test_synthetic_walk(tmp_path: Path) -> None:
    """The procedural tired walk (CMU skeleton, 120 fps), retargeted as stylize retargets its input."""
    from reslgan.data import synthetic
    from reslgan.mocap import retarget

    clip = synthetic.generate_clip("tired", "walk", seed=3, seconds=3.0)
    positions = retarget.retarget(retarget.drop_tpose_frame(clip), fps=FPS).positions
    path = write_stylized(positions, tmp_path / "synthetic_tired_walk.bvh")
    assert check_against_blender(path, tmp_path) < TOLERANCE_M


@pytest.mark.shared
def test_real_cmu_walk(tmp_path: Path, shared_mocap: Path) -> None:
    """CMU 12_01 (MotionBuilder-2010 release), retargeted onto the canonical skeleton at 60 fps."""
    from reslgan.mocap import retarget

    clip = bvh.read(shared_mocap / "cmu/mb2010/12_01.bvh")
    positions = retarget.retarget(retarget.drop_tpose_frame(clip), fps=FPS).positions
    path = write_stylized(positions, tmp_path / "12_01_canonical.bvh")
    assert check_against_blender(path, tmp_path) < TOLERANCE_M


@pytest.mark.shared
@pytest.mark.slow
def test_real_stylize_output(tmp_path: Path, shared_mocap: Path, tiny_model: Path) -> None:
    """What `reslgan stylize` itself writes: the tiny real model's tired 12_01 (feet fixed)."""
    from reslgan.inference import stylize

    out = tmp_path / "12_01_tired.bvh"
    from reslgan.inference.options import StylizeOptions

    canonical = StylizeOptions(fix_feet=True, rig="canonical")
    stylize.stylize_file(tiny_model, "tired", shared_mocap / "cmu/mb2010/12_01.bvh", out, canonical)
    assert bvh.read(out).skeleton.names == CANONICAL.names
    assert check_against_blender(out, tmp_path) < TOLERANCE_M


#: Real files of the rigs ../shared/mocap holds; their own-rig outputs (the bundled model's old).
OWN_RIGS = ["cmu/mb2010/12_01.bvh", "styled/bandai2/dataset-2_walk_normal_001.bvh", "cmu/iclone_cc/002_01.bvh",
            "cmu/iclone_cc/003_01.bvh", "styled/bfa_m21/DEPRESSED.bvh", "cmu/daz/85_02.bvh"]  # fmt: skip


def _leg_scale(path: Path) -> float:
    """Metres per file unit that give the file's rig a 0.9 m leg (hip -> knee -> ankle)."""
    from reslgan.mocap import retarget
    from reslgan.mocap.skeleton import canonical_leg_length

    return retarget.retarget(bvh.read(path)).scale * 0.9 / canonical_leg_length()


@pytest.mark.shared
@pytest.mark.parametrize("relpath", OWN_RIGS)
def test_own_rig_output(tmp_path: Path, shared_mocap: Path, relpath: str) -> None:
    """What `reslgan stylize` writes by default, on the input's own rig: Blender reads every bone where our FK
    of the file puts it, within 1 mm on a 0.9 m leg."""
    from reslgan.inference import stylize

    out = tmp_path / f"{Path(relpath).stem}_old.bvh"
    stylize.stylize_file(None, "old", shared_mocap / relpath, out)
    assert bvh.read(out).skeleton.names == bvh.read(shared_mocap / relpath).skeleton.names
    assert check_against_blender(out, tmp_path, _leg_scale(out)) < TOLERANCE_M


def test_own_rig_output_of_a_mixamo_rig_with_fingers(tmp_path: Path) -> None:
    """A Mixamo rig (written by tests/test_rigs.py: prefix, clavicles, fingers rotating, offsets jittered)."""
    from test_rigs import _write, mixamo

    from reslgan.inference import stylize

    src = _write(tmp_path, mixamo(), name="mixamo_walk", jitter=5)
    out = tmp_path / "mixamo_old.bvh"
    stylize.stylize_file(None, "old", src, out)
    assert len(bvh.read(out).skeleton.names) == len(bvh.read(src).skeleton.names) > 60
    assert check_against_blender(out, tmp_path, _leg_scale(out)) < TOLERANCE_M


# ------------------------------------------------------------------- stylize in Blender's Python (numpy only)

# Runs inside the bpy interpreter: what it has and lacks, then stylize in-process beside bpy (as an add-on would).
# argv: model, style, input BVH, output BVH, JSON output path.
BPY_STYLIZE_SCRIPT = r"""
import importlib.util
import json
import sys

import numpy

model, style, src, dst, out_path = sys.argv[-5:]
absent = {name: importlib.util.find_spec(name) is None for name in ("torch", "scipy", "h5py", "pyarrow")}
import bpy  # noqa: E402

import reslgan  # noqa: E402
from reslgan.inference import stylize  # noqa: E402
from reslgan.inference.options import StylizeOptions

stylize.stylize_file(model, style, src, dst)
loaded = sorted({m.split(".")[0] for m in sys.modules} & {"torch", "scipy", "h5py", "pyarrow", "matplotlib"})
with open(out_path, "w") as fh:
    json.dump({"numpy": numpy.__version__, "absent": absent, "loaded": loaded, "reslgan": reslgan.__file__,
               "blender": bpy.app.version_string, "executable": sys.executable}, fh)
"""


def _small_model(path: Path) -> Path:
    """A small untrained GAN model file (the real npz format; fixed seeds): G with a posture prior, R, delta mode."""
    import torch

    from reslgan.train.models import Generator, GeneratorConfig, RefineConfig, RefineNet, save_trained

    torch.manual_seed(0)
    gen = Generator(3, GeneratorConfig(enc_hidden=32, hidden=32, keep_root=True, output_init_scale=3.0))
    with torch.no_grad():
        gen.posture_prior.normal_(0.0, 0.3)
    ref = RefineNet(RefineConfig(channels=(16, 16), upsample="linear"))
    meta = {"styles": ["old", "tired", "zombie"], "neutral": "neutral", "mean": [0.0] * 66, "std": [1.0] * 66,
            "generator_config": gen.config.to_dict(), "refine_config": ref.config.to_dict(), "variant": "full",
            "fps": FPS, "refine_window": 32, "refine_hop": 16, "refine_mode": "delta", "smooth_sigma_frames": 3.0}
    save_trained(path, gen.eval(), ref.eval(), meta)
    return path


def _run_bpy_python(args: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    """The bpy interpreter as a user runs it: reslgan from its own install (no PYTHONPATH), outside the checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return subprocess.run([BPY_PYTHON, *args], capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env,
                          check=False)  # fmt: skip


def _source_bvh(tmp_path: Path, shared: Path | None) -> Path:
    """The real CMU 12_01 (with ../shared/mocap), else a synthetic neutral walk on the CMU skeleton (120 fps)."""
    if shared is not None:
        return shared / "cmu/mb2010/12_01.bvh"
    from reslgan.data import synthetic

    path = tmp_path / "neutral_walk.bvh"  # with a T-pose frame 0, as `reslgan synth` writes
    bvh.write(synthetic.generate_clip("neutral", "walk", seed=5, seconds=2.5), path)
    return path


@pytest.mark.parametrize("source", ["synthetic", pytest.param("real", marks=pytest.mark.shared)])
def test_stylize_in_blenders_python_numpy_only(tmp_path: Path, source: str, request: pytest.FixtureRequest) -> None:
    """`python -m reslgan stylize` in the bpy venv (NumPy 1.x, neither torch nor scipy) writes our BVH (≤ 1e-5
    file units, on the input's own rig)."""
    if os.path.abspath(BPY_PYTHON) == os.path.abspath(sys.executable):  # not resolved: venvs link one binary
        pytest.skip("bpy is in this interpreter, which has torch and scipy; the numpy-only check needs bpy's own "
                    "venv (make test-blender: .venv/blender) or RESLGAN_BPY_PYTHON")  # fmt: skip
    from reslgan.cli import main

    shared = request.getfixturevalue("shared_mocap") if source == "real" else None
    src, model = _source_bvh(tmp_path, shared), _small_model(tmp_path / "small.npz")
    # Here (NumPy 2, torch installed): the reference output, and the input unchanged (strength 0).
    assert main(["stylize", "--model", str(model), "--style", "tired", str(src), "-o", str(tmp_path / "here.bvh")]) == 0
    assert main(["stylize", "--model", str(model), "--style", "tired", "--strength", "0", str(src), "-o",
                 str(tmp_path / "unchanged.bvh")]) == 0  # fmt: skip

    # There: what the interpreter has, then stylize beside bpy in one process.
    probe, facts = tmp_path / "bpy_stylize.py", tmp_path / "bpy_stylize.json"
    probe.write_text(BPY_STYLIZE_SCRIPT)
    proc = _run_bpy_python([str(probe), str(model), "tired", str(src), str(tmp_path / "addon.bvh"), str(facts)],
                           tmp_path)  # fmt: skip
    assert proc.returncode == 0 and facts.is_file(), (
        f"stylize in {BPY_PYTHON} failed ({proc.returncode}; `make test-blender` installs reslgan there with "
        f"pip install --no-deps -e . and PyYAML):\n{proc.stderr[-4000:]}"
    )
    info = json.loads(facts.read_text())
    print(f"{BPY_PYTHON}: NumPy {info['numpy']}, Blender {info['blender']}, reslgan from {info['reslgan']}")
    assert int(info["numpy"].split(".")[0]) == 1, f"NumPy {info['numpy']} in {BPY_PYTHON}: expected bpy's 1.x"
    assert info["absent"] == {"torch": True, "scipy": True, "h5py": True, "pyarrow": True}, info["absent"]
    assert info["loaded"] == []
    assert Path(info["reslgan"]).resolve().is_relative_to(REPO), (
        f"{BPY_PYTHON} imports reslgan from {info['reslgan']}, not this checkout ({REPO}): reinstall it there"
    )

    # There, as a user runs it: the console entry point's module.
    proc = _run_bpy_python(["-W", "error::DeprecationWarning", "-m", "reslgan", "stylize", "--model", str(model),
                            "--style", "tired", str(src), "-o", str(tmp_path / "there.bvh")], tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert proc.stdout.startswith(f"{tmp_path / 'there.bvh'}: ")

    here = bvh.read(tmp_path / "here.bvh")
    assert here.skeleton.names == bvh.read(src).skeleton.names  # on the input's own rig
    reference = motion_positions(here)
    changed = np.linalg.norm(reference - motion_positions(bvh.read(tmp_path / "unchanged.bvh")), axis=-1).max()
    assert changed > 0.01, f"the model hardly changes the motion ({changed:.4f} file units): the check is vacuous"
    for name in ("there.bvh", "addon.bvh"):
        motion = bvh.read(tmp_path / name)
        assert motion.skeleton.names == here.skeleton.names and motion.n_frames == here.n_frames
        assert motion.fps == pytest.approx(here.fps, rel=1e-9)
        err = np.linalg.norm(motion_positions(motion) - reference, axis=-1).max()
        print(f"{source} {name}: {motion.n_frames} frames, max joint distance to this interpreter's output "
              f"{err:.2e} file units (the model moves joints up to {changed:.2f})")  # fmt: skip
        assert err <= 1e-5, f"{name}: {err:.2e} m from the output under NumPy {np.__version__}"


# ------------------------------------------------------------------- the add-on (make blender-addon's zip)

# Runs inside the bpy interpreter: install and enable the zip, import IN, stylize it with the operator, then import
# the CLI's own-rig output of IN and record both armatures' bone heads over their actions.
# argv: zip, IN, REF (or "-"), JSON out, then the operator's options as JSON.
ADDON_SCRIPT = r"""
import importlib.abc, importlib.machinery, json, os, sys

zip_path, bvh_path, ref_path, out_path, options = sys.argv[-5:]
scripts = os.environ["BLENDER_USER_SCRIPTS"]


class OnlyTheAddon(importlib.abc.MetaPathFinder):
    # reslgan and PyYAML only from the add-on's lib/, and none of what Blender's Python lacks
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in ("torch", "scipy", "h5py", "pyarrow", "matplotlib", "pandas"):
            raise ImportError(f"{name} is not in Blender's Python")
        if top in ("reslgan", "yaml"):
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            if spec is None or not (spec.origin or "").startswith(scripts):
                raise ImportError(f"{name} would come from {spec and spec.origin}, outside the add-on")
            return spec
        return None


sys.meta_path.insert(0, OnlyTheAddon())
import bpy
from bpy_extras import anim_utils

bpy.ops.preferences.addon_install(filepath=zip_path)
bpy.ops.preferences.addon_enable(module="reslgan_blender")
bpy.ops.import_anim.bvh(filepath=bvh_path, update_scene_fps=True)
scene, obj = bpy.context.scene, bpy.context.active_object


def keys(action):
    bag = anim_utils.action_get_channelbag_for_slot(action, action.slots[0])
    return [[fc.data_path, fc.array_index, [tuple(k.co) for k in fc.keyframe_points]] for fc in bag.fcurves]


def heads(o):
    first, last = (int(round(f)) for f in o.animation_data.action.frame_range)
    out = []
    for frame in range(first, last + 1):
        scene.frame_set(frame)
        out.append([list(o.matrix_world @ pb.head) for pb in o.pose.bones])
    return out


original = obj.animation_data.action
before = keys(original)
facts = {"reslgan": None, "error": None, "panel": hasattr(bpy.types, "RESLGAN_PT_panel")}
scene.reslgan.style = "old"  # the panel's style list is the bundled model's styles
facts["panel_style"] = scene.reslgan.style
try:
    facts["result"] = sorted(bpy.ops.reslgan.stylize(**json.loads(options)))
except RuntimeError as exc:
    facts["error"] = str(exc)
else:
    new = obj.animation_data.action
    facts.update(new=new.name, original=original.name, unchanged=keys(original) == before,
                 kept=original.name in bpy.data.actions and original.use_fake_user, got=heads(obj),
                 names=[pb.name for pb in obj.pose.bones], reslgan=sys.modules["reslgan"].__file__,
                 yaml=sys.modules["yaml"].__file__)
    if ref_path != "-":
        bpy.ops.import_anim.bvh(filepath=ref_path, update_scene_fps=False)
        facts["want"] = heads(bpy.context.active_object)
with open(out_path, "w") as fh:
    json.dump(facts, fh)
"""


@pytest.fixture(scope="module")
def addon_zip(tmp_path_factory) -> Path:
    """`make blender-addon`'s zip, built from this checkout."""
    out = tmp_path_factory.mktemp("addon") / "reslgan_blender.zip"
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "build_blender_addon.py"), "-o", str(out)],
                          capture_output=True, text=True, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def _run_addon(zip_path: Path, src: Path, ref: Path | None, tmp_path: Path, **options) -> dict:
    """The add-on's operator on ``src`` in the bpy interpreter (a fresh user scripts folder), as JSON facts."""
    out = tmp_path / f"{src.stem}.addon.json"
    script = tmp_path / "addon_run.py"
    script.write_text(ADDON_SCRIPT)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["BLENDER_USER_SCRIPTS"] = str(tmp_path / "scripts")
    proc = subprocess.run([BPY_PYTHON, str(script), str(zip_path), str(src), str(ref or "-"), str(out),
                           json.dumps(options)], capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env,
                          check=False)  # fmt: skip
    assert proc.returncode == 0 and out.is_file(), f"the add-on run failed ({proc.returncode}):\n{proc.stderr[-4000:]}"
    return json.loads(out.read_text())


ADDON_RIGS = ["cmu/mb2010/12_01.bvh", "styled/bandai2/dataset-2_walk_normal_001.bvh", "cmu/iclone_cc/003_01.bvh"]


def _check_addon(addon_zip: Path, src: Path, tmp_path: Path, cli_options: list[str], **options) -> None:
    """The operator's new action plays what `reslgan stylize` writes for the file (Blender's import of it), every
    bone on every frame within 1 mm on a 0.9 m leg; the original action's keys are unchanged."""
    from reslgan.cli import main

    ref = tmp_path / "ref.bvh"
    assert main(["stylize", *cli_options, str(src), "-o", str(ref)]) == 0
    facts = _run_addon(addon_zip, src, ref, tmp_path, **options)
    assert facts["error"] is None and facts["result"] == ["FINISHED"]
    assert facts["panel"] and facts["panel_style"] == "old"
    suffix = options.get("mix") or options["style"]
    assert facts["new"] == f"{facts['original']}_{suffix}" and facts["unchanged"] and facts["kept"]
    assert Path(facts["reslgan"]).is_relative_to(tmp_path / "scripts") and "lib" in Path(facts["yaml"]).parts
    got, want = np.array(facts["got"]), np.array(facts["want"])
    assert facts["names"] == list(bvh.read(src).skeleton.names) and got.shape == want.shape
    err = np.linalg.norm(got - want, axis=-1) * _leg_scale(src)
    moved = np.linalg.norm(got - np.array(facts["got"])[:1], axis=-1).max() * _leg_scale(src)
    print(f"{src.name}: add-on vs CLI, {got.shape[0]} frames, {got.shape[1]} bones: max {err.max() * 1e3:.4f} mm, "
          f"mean {err.mean() * 1e3:.4f} mm (on a 0.9 m leg)")  # fmt: skip
    assert err.max() < TOLERANCE_M and moved > 0.5  # and the bones do move (a walk)


@pytest.mark.shared
@pytest.mark.parametrize("relpath", ADDON_RIGS)
def test_addon_stylizes_an_imported_armature(addon_zip: Path, tmp_path: Path, shared_mocap: Path, relpath: str) -> None:
    _check_addon(addon_zip, shared_mocap / relpath, tmp_path, ["--style", "old"], style="old")


def test_addon_on_a_mixamo_rig_with_options(addon_zip: Path, tmp_path: Path) -> None:
    """A Mixamo rig (fingers, clavicles, prefix) with the panel's other choices, against the CLI's same choices."""
    from test_rigs import _write, mixamo

    src = _write(tmp_path, mixamo(), name="mixamo_walk", jitter=5)
    _check_addon(addon_zip, src, tmp_path, ["--style", "tired", "--pace", "style", "--posture", "keep",
                                            "--strength", "0.5", "--no-fix-feet"],
                 style="tired", pace="style", posture="keep", strength=0.5, fix_feet=False)  # fmt: skip


@pytest.mark.shared
def test_addon_steers_the_style_as_the_cli_does(addon_zip: Path, tmp_path: Path, shared_mocap: Path) -> None:
    """The panel's posture/dynamics split, body parts and mix, against the CLI's same flags."""
    _check_addon(addon_zip, shared_mocap / ADDON_RIGS[1], tmp_path,
                 ["--mix", "old:0.5,tired:0.5", "--posture-strength", "1.5", "--dynamics-strength", "0.5",
                  "--parts", "upper"],
                 style="old", mix="old:0.5,tired:0.5", split=True, posture_strength=1.5, dynamics_strength=0.5,
                 parts="upper")  # fmt: skip


def test_addon_reports_a_rig_it_cannot_map(addon_zip: Path, tmp_path: Path) -> None:
    from test_rigs import _without, _write, mixamo

    src = _write(tmp_path, _without(_without(mixamo(), "mixamorig:LeftForeArm"), "mixamorig:Neck"), name="broken")
    facts = _run_addon(addon_zip, src, None, tmp_path, style="old")
    assert facts["error"] is not None and "LeftForeArm" in facts["error"] and "Neck1" in facts["error"]
    assert "the panel's Joint map field" in facts["error"]
