"""The torch-free inference engine: numpy G and R equal the torch modules, the model file is pickle-free,
the stylize path imports neither torch nor scipy, and its numpy stand-ins equal scipy."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from reslgan.data import features, filters
from reslgan.inference.engine import load_trained
from reslgan.inference.model_file import load_model_file
from reslgan.mocap import rotations
from reslgan.train.models import Generator, GeneratorConfig, RefineConfig, RefineNet, refine_output, refine_windowed
from reslgan.train.models.torch_io import convert_model, load_torch_networks, save_torch, save_trained

ROOT_DIR = Path(__file__).resolve().parents[1]


def _model(path: Path, *, keep_root: bool, upsample: str, mode: str, sigma: float = 3.0) -> Path:
    torch.manual_seed(0)
    gen = Generator(3, GeneratorConfig(enc_hidden=48, hidden=32, keep_root=keep_root, output_init_scale=3.0))
    with torch.no_grad():
        gen.posture_prior.normal_(0.0, 0.3)
    ref = RefineNet(RefineConfig(channels=(24, 16), upsample=upsample))
    rng = np.random.default_rng(1)
    meta = {"styles": ["old", "tired", "zombie"], "neutral": "neutral", "mean": rng.normal(size=66).tolist(),
            "std": (0.5 + rng.random(66)).tolist(), "generator_config": gen.config.to_dict(),
            "refine_config": ref.config.to_dict(), "variant": "full", "fps": 60.0, "refine_window": 32,
            "refine_hop": 16, "refine_mode": mode, "smooth_sigma_frames": sigma, "seed": 4}  # fmt: skip
    save_trained(path, gen.eval(), ref.eval(), meta)
    return path


@pytest.mark.parametrize(("keep_root", "upsample", "mode"),
                         [(False, "nearest", "full"), (True, "linear", "delta"), (True, "linear", "none")])  # fmt: skip
def test_numpy_engine_equals_torch(tmp_path: Path, keep_root: bool, upsample: str, mode: str) -> None:
    path = _model(tmp_path / "m.npz", keep_root=keep_root, upsample=upsample, mode=mode)
    record, gen, ref = load_torch_networks(path)
    model = load_trained(path)
    feats = np.random.default_rng(2).normal(size=(157, 66))
    x = torch.as_tensor(model.normalise(feats))
    with torch.no_grad():
        m = gen(x[None], torch.tensor([1]))[0]
        assert np.abs(model.generator(x.numpy()[None], np.array([1]))[0][0] - m.numpy()).max() < 1e-5
        assert np.abs(model.refine(x.numpy()[None])[0] - ref(x[None])[0].numpy()).max() < 1e-5
        want = refine_output(mode, lambda z: refine_windowed(ref, z, 32, 16), m, x, 3.0, 0.7).numpy()
    got = model.stylize(feats, "tired", 0.7)
    assert np.abs((got - feats) / record.std).max() > 0.01  # it did change the motion
    want = want.astype(np.float64) * record.std + record.mean
    if keep_root:
        want[:, features.ROOT] = feats[:, features.ROOT]
        assert np.array_equal(got[:, features.ROOT], feats[:, features.ROOT])  # bit for bit
    assert np.abs((got - want) / record.std).max() < 1e-5  # every normalised output feature


def test_batched_clips_equal_each_alone(tmp_path: Path) -> None:
    model = load_trained(_model(tmp_path / "m.npz", keep_root=True, upsample="linear", mode="delta"))
    rng = np.random.default_rng(3)
    clips = [rng.normal(size=(n, 66)) for n in (150, 140, 20, 90, 7)]
    styles = ["old", "tired", "zombie", "tired", "old"]
    batched = model.stylize_many(clips, styles)
    for clip, style, out in zip(clips, styles, batched, strict=True):
        assert np.abs(out - model.stylize(clip, style)).max() < 1e-5


def test_model_file_is_pickle_free_and_versioned(tmp_path: Path) -> None:
    path = _model(tmp_path / "m.npz", keep_root=True, upsample="linear", mode="delta")
    with np.load(path, allow_pickle=False) as z:  # plain arrays only
        assert {"meta", "norm/mean", "generator/posture_prior", "refine/enc.0.weight"} <= set(z.files)
    record, gen, ref = load_model_file(path)
    assert record.version == 1 and record.styles == ["old", "tired", "zombie"] and record.extra["seed"] == 4
    assert record.refine_mode == "delta" and record.generator_config["keep_root"] is True
    newer = tmp_path / "newer.npz"
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["meta"] = np.array(str(arrays["meta"]).replace('"version": 1', '"version": 9'))
    np.savez(newer, **arrays)
    with pytest.raises(ValueError, match=r"newer\.npz: model file version 9 is newer"):
        load_model_file(newer)


def _legacy_file(tmp_path: Path) -> Path:
    """A torch-era GAN model file (``reslgan-gan-v1``: ``torch.save`` of state_dicts and a meta dict, no prior)."""
    path = _model(tmp_path / "m.npz", keep_root=False, upsample="nearest", mode="full")
    record, gen, ref = load_torch_networks(path)
    meta = {**{k: getattr(record, k) for k in ("styles", "neutral", "fps", "variant", "refine_window", "refine_hop",
                                                 "refine_mode", "generator_config", "refine_config")},
            "mean": record.mean.tolist(), "std": record.std.tolist(), "smooth_sigma_frames": 0.0}  # fmt: skip
    old_state = {k: v for k, v in gen.state_dict().items() if k != "posture_prior"}  # written before the prior
    save_torch({"format": "reslgan-gan-v1", "generator": old_state, "refine": ref.state_dict(), "meta": meta},
               tmp_path / "old.pt")  # fmt: skip
    return tmp_path / "old.pt"


def _reslgan(*args: str, no_torch: bool = False) -> subprocess.CompletedProcess:
    """``python -m reslgan ARGS`` in a subprocess; ``no_torch``: as on the numpy-only install (torch unimportable)."""
    block = "import sys; sys.modules['torch'] = None; " if no_torch else ""
    code = f"{block}import sys; from reslgan.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT_DIR,
                          timeout=300)  # fmt: skip


def test_torch_era_model_file_converts(tmp_path: Path) -> None:
    """Inference reads npz files only; a torch-era file says how to convert it, and converts to the same G and R."""
    from reslgan.train.models.torch_io import read_legacy

    _legacy_file(tmp_path)
    with pytest.raises(ValueError, match=r"old\.pt: a torch-era model file \(reslgan-gan-v1\); convert it"):
        load_trained(tmp_path / "old.pt")
    record, gen, _ = read_legacy(tmp_path / "old.pt")
    converted = load_trained(convert_model(tmp_path / "old.pt", tmp_path / "new.npz"))
    assert converted.styles == record.styles
    assert np.array_equal(converted.generator.embedding, gen["style_embedding.weight"])
    assert np.abs(converted.generator.prior).max() == 0.0  # no prior in the old file: a zero prior


def test_gaussian_filter_and_rotations_equal_scipy() -> None:
    rng = np.random.default_rng(6)
    x = rng.normal(size=(200, 3))
    for sigma in (0.7, 4.0, 9.3):
        taps = filters.gaussian_taps(sigma, filters.scipy_radius(sigma))
        want = gaussian_filter1d(x, sigma, axis=0, mode="nearest")
        assert np.abs(filters.smooth(x, taps, axis=0) - want).max() < 1e-12
    q = rng.normal(size=(500, 4))
    assert np.abs(rotations.quat_to_matrix(q) - Rotation.from_quat(q).as_matrix()).max() < 1e-12
    locked = rotations.euler_to_quat(np.array([[30.0, 90.0, 20.0], [10.0, -90.0, 50.0]]), "ZYX")
    for order in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy warns at gimbal lock
            want = Rotation.from_quat(q).as_euler(order, degrees=True)
        assert np.abs(rotations.quat_to_euler(q, order) - want).max() < 1e-9
        for qs in (q, locked):  # at gimbal lock the angles differ from scipy's, the rotation must not
            back = rotations.euler_to_quat(rotations.quat_to_euler(qs, order), order)
            unit = qs / np.linalg.norm(qs, axis=-1, keepdims=True)
            assert np.abs(np.abs(np.sum(back * unit, axis=-1)) - 1.0).max() < 1e-12


def test_foot_fix_refit_equals_a_second_ik() -> None:
    from reslgan.inference import footfix
    from reslgan.mocap.kinematics import forward_kinematics, inverse_kinematics, refit_chain
    from reslgan.mocap.skeleton import CANONICAL

    rng = np.random.default_rng(7)
    pose = CANONICAL.offsets.copy()
    for k in range(1, len(CANONICAL)):
        pose[k] = pose[CANONICAL.parents[k]] + CANONICAL.offsets[k]
    raw = pose[None] + rng.normal(0, 0.01, size=(40, len(CANONICAL), 3)) + [0.0, 0.9, 0.0]
    quats, root = inverse_kinematics(raw)
    translations = np.broadcast_to(CANONICAL.offsets, (40, len(CANONICAL), 3)).copy()
    translations[:, 0] = root
    projected = forward_kinematics(CANONICAL, quats, translations)[0]
    moved = projected.copy()
    knee, ankle = CANONICAL.index("LeftLeg"), CANONICAL.index("LeftFoot")
    new_knee, new_ankle = footfix.two_bone_ik(moved[:, knee - 1], moved[:, knee], moved[:, ankle],
                                              moved[:, ankle] + [0.03, 0.0, -0.02])  # fmt: skip
    shift = new_ankle - moved[:, ankle]
    moved[:, knee], moved[:, ankle] = new_knee, new_ankle
    moved[:, ankle + 1] += shift
    refit = refit_chain(quats, root, moved, footfix.LEG_JOINTS)
    again, _ = inverse_kinematics(moved)
    assert np.abs(forward_kinematics(CANONICAL, refit, translations)[0] - moved).max() < 1e-9
    assert np.abs(np.abs(np.sum(refit * again, axis=-1)) - 1.0).max() < 1e-12


def test_stylize_path_imports_neither_torch_nor_scipy(tmp_path: Path) -> None:
    from reslgan.cli import main

    assert main(["synth", str(tmp_path / "synth"), "--clips-per-style", "1", "--styles", "neutral", "--actions",
                 "walk", "--seconds", "2"]) == 0  # fmt: skip
    bvh = next((tmp_path / "synth").rglob("*.bvh"))
    model = _model(tmp_path / "m.npz", keep_root=True, upsample="linear", mode="delta")
    code = (
        "import sys; from reslgan.cli import main\n"
        f"rc = main(['stylize', '--model', {str(model)!r}, '--style', 'tired', {str(bvh)!r}, '-o', "
        f"{str(tmp_path / 'out.bvh')!r}])\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'scipy', 'h5py', 'pyarrow'))\n"
        "print('IMPORTED', bad); sys.exit(rc or (1 if bad else 0))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT_DIR, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "IMPORTED []" in proc.stdout and (tmp_path / "out.bvh").stat().st_size > 1000


def test_convert_model_cli(tmp_path: Path) -> None:
    """`reslgan convert-model OLD.pt -o NEW.npz`: the same record and weights, in the npz file inference reads."""
    old = _legacy_file(tmp_path)
    new = tmp_path / "out" / "new.npz"
    proc = _reslgan("convert-model", str(old), "-o", str(new))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{new}: reslgan-model v1, variant full, 3 styles (old, tired, zombie)")
    assert not [p.name for p in new.parent.iterdir() if p != new]  # atomic: no temporary left beside it
    with np.load(new, allow_pickle=False) as z:  # pickle-free, the npz layout of reslgan.inference.model_file
        assert {"meta", "norm/mean", "norm/std", "generator/posture_prior", "refine/enc.0.weight"} <= set(z.files)
    from reslgan.train.models.torch_io import read_legacy

    (rec_old, gen_old, ref_old), (rec_new, gen_new, ref_new) = read_legacy(old), load_model_file(new)
    assert rec_new.to_json() == rec_old.to_json()
    assert np.array_equal(rec_new.mean, rec_old.mean) and np.array_equal(rec_new.std, rec_old.std)
    for a, b in ((gen_old, gen_new), (ref_old, ref_new)):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    feats = np.random.default_rng(8).normal(size=(90, 66))
    after = load_trained(new)  # the same weights and record: the motion the torch-era file gave
    assert all(np.isfinite(after.stylize(feats, style, 0.8)).all() for style in ("old", "zombie"))


@pytest.mark.parametrize("case", ["missing", "text", "npz", "refine", "same"])
def test_convert_model_cli_bad_input_is_one_line(tmp_path: Path, case: str) -> None:
    src, out = tmp_path / "in.pt", tmp_path / "new.npz"
    if case == "text":
        src.write_text("not a model file\n")
        expect = f"{src}: not a readable reslgan model file"
    elif case == "npz":
        src = _model(tmp_path / "m.npz", keep_root=True, upsample="linear", mode="delta")
        expect = f"{src}: already a reslgan-model (npz) model file; nothing to convert"
    elif case == "refine":
        save_torch({"format": "reslgan-refine-v1", "refine": {}, "meta": {}}, src)
        expect = f"{src}: expected a 'reslgan-gan-v1' model file, found 'reslgan-refine-v1'"
    elif case == "same":
        src = out = _legacy_file(tmp_path)
        expect = f"{out}: the output must not be the input file"
    else:
        expect = f"{src}: model file not found"
    before = out.read_bytes() if out.exists() else None
    proc = _reslgan("convert-model", str(src), "-o", str(out))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith(f"error: {expect}") and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert (out.read_bytes() if out.exists() else None) == before  # nothing written, nothing overwritten
    assert not [p.name for p in tmp_path.iterdir() if ".tmp" in p.name]  # no temporaries left


def test_no_torch_error_names_a_command_that_converts(tmp_path: Path) -> None:
    """Without torch a torch-era file is refused with a command to run; that command, run as written, converts."""
    import re
    import shlex

    from reslgan.cli import main

    old = _legacy_file(tmp_path)
    proc = _reslgan("stylize", "--model", str(old), "--list-styles", no_torch=True)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert "torch-era model file (reslgan-gan-v1)" in proc.stderr
    command = shlex.split(re.search(r"\((reslgan convert-model [^)]*)\)", proc.stderr).group(1))
    assert command == ["reslgan", "convert-model", str(old), "-o", "MODEL.npz"]
    new = tmp_path / "MODEL.npz"
    proc = _reslgan(*command[1:-1], str(new))  # where torch is installed
    assert proc.returncode == 0, proc.stderr
    proc = _reslgan("convert-model", str(old), "-o", str(new), no_torch=True)  # and where it is not: says why
    assert proc.returncode == 2 and proc.stderr.startswith(f"error: {old}: convert-model reads torch-era model "
                                                           "files and needs torch"), proc.stderr  # fmt: skip
    assert main(["synth", str(tmp_path / "synth"), "--clips-per-style", "1", "--styles", "neutral", "--actions",
                 "walk", "--seconds", "1"]) == 0  # fmt: skip
    bvh = next((tmp_path / "synth").rglob("*.bvh"))
    proc = _reslgan("stylize", "--model", str(new), "--style", "tired", str(bvh), "-o", str(tmp_path / "o.bvh"),
                    no_torch=True)  # fmt: skip
    assert proc.returncode == 0 and (tmp_path / "o.bvh").stat().st_size > 1000, proc.stderr


def test_base_install_is_numpy_and_pyyaml() -> None:
    """`pip install reslgan` (what make test-blender puts beside bpy) pulls numpy and PyYAML only, numpy 1.x allowed."""
    import re
    import tomllib

    deps = tomllib.loads((ROOT_DIR / "pyproject.toml").read_text())["project"]["dependencies"]
    names = {re.match(r"[A-Za-z0-9_.-]+", d).group(0).lower(): d for d in deps}
    assert set(names) == {"numpy", "pyyaml"}, deps
    assert "<2" not in names["numpy"] and ">=2" not in names["numpy"], names["numpy"]  # 1.x (bpy) and 2.x
