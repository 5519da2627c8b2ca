"""Built-in rigs without files in ../shared/mocap (Mixamo, CMU 3ds Max, BioVision 19 joints): detection
from joint names, retargeting, near-miss errors and ``reslgan inspect``, on BVH files written here.

Each rig is written with its own names, hierarchy, extra joints (clavicles, LHipJoint, lowerneck,
fingers, HeadTop_End), rotation order and units. The offsets of the joints the retarget picks out
keep the canonical proportions, and every joint it does not pick out stays unrotated, so the picked
joints move exactly as on the canonical skeleton: retargeting must then give back the source FK
positions times the scale, up to the 6-decimal rounding of the written offsets (about 1e-8 m here;
checked to 1 micrometre, far below the millimetre that matters).
``test_other_proportions_keep_bone_directions`` drops both conditions and checks what the IK
guarantees then: canonical bone lengths and the source's bone directions.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from reslgan import cli
from reslgan.mocap import bvh, retarget
from reslgan.mocap.kinematics import end_site_positions, forward_kinematics
from reslgan.mocap.retarget import END, FAMILIES, JOINT_MAP_HINT, RetargetError, detect_family, matching_families
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_NAMES, CMU_UNIT_M, canonical_leg_length

C = dict(zip(CANONICAL_NAMES, CANONICAL.offsets, strict=True))  # canonical rest offsets, metres
TIP = {CANONICAL_NAMES[k]: v for k, v in CANONICAL.end_sites.items()}  # canonical End Sites, metres
LENGTHS = CANONICAL.bone_lengths()
FPS = 30.0
FRAMES = 24
SIDES = (("Left", 1.0), ("Right", -1.0))
ALL_FAMILIES = ", ".join(FAMILIES)


@dataclass(frozen=True)
class Rig:
    """A rig to write as BVH: joints (name, parent, offset m, End Site offset m or None), parents first."""

    family: str
    unit: float  # file units per metre
    order: str  # rotation channel order, e.g. "ZXY"
    joints: tuple[tuple[str, str | None, np.ndarray, np.ndarray | None], ...]
    roles: dict[str, str]  # canonical joint -> rig joint or '<joint>/end': the map detection must find


def _joint(name: str, parent: str | None, offset, end=None) -> tuple:
    return (name, parent, np.asarray(offset, dtype=float), None if end is None else np.asarray(end, dtype=float))


def _roles(template: dict[str, str], prefix: str = "") -> dict[str, str]:
    """Canonical -> rig joint for both sides ('{S}' -> Left/Right, '{L}' -> L/R), in canonical order."""
    out = {}
    for key, value in template.items():
        for side, _ in SIDES if "{S}" in key else (("", 0.0),):
            out[key.replace("{S}", side)] = prefix + value.replace("{S}", side).replace("{L}", side[:1])
    return {name: out[name] for name in CANONICAL_NAMES}


def mixamo(prefix: str = "mixamorig:", fingers: bool = True, unit: float = 100.0) -> Rig:
    """Mixamo: Hips-Spine-Spine1-Spine2-Neck-Head, clavicles (LeftShoulder), 5 fingers of 4 joints; cm."""
    p = prefix
    j = [
        _joint(p + "Hips", None, [0.0, 0.95, 0.0]),
        _joint(p + "Spine", p + "Hips", 0.45 * C["Spine"]),
        _joint(p + "Spine1", p + "Spine", 0.55 * C["Spine"]),
        _joint(p + "Spine2", p + "Spine1", C["Spine1"]),
        _joint(p + "Neck", p + "Spine2", C["Neck1"]),
        _joint(p + "Head", p + "Neck", C["Head"]),
        _joint(p + "HeadTop_End", p + "Head", TIP["Head"], [0.0, 0.02, 0.0]),
    ]
    for side, x in SIDES:
        s = p + side
        arm = C[side + "Arm"]
        hand_end = None if fingers else C[side + "HandIndex1"]
        j += [
            _joint(s + "Shoulder", p + "Spine2", arm * [0.3, 1.0, 1.0]),
            _joint(s + "Arm", s + "Shoulder", arm * [0.7, 0.0, 0.0]),
            _joint(s + "ForeArm", s + "Arm", C[side + "ForeArm"]),
            _joint(s + "Hand", s + "ForeArm", C[side + "Hand"], hand_end),
        ]
        if fingers:
            bases = {"Thumb": [0.012, -0.01, 0.025], "Index": [0.04, 0.0, 0.022], "Middle": C["LeftHandIndex1"],
                     "Ring": [0.04, 0.0, -0.011], "Pinky": [0.035, 0.0, -0.022]}  # fmt: skip
            for finger, base in bases.items():
                parent = s + "Hand"
                for k in range(1, 5):
                    offset = np.multiply(base, [x, 1.0, 1.0]) if k == 1 else [x * 0.03 * (1.0 - 0.15 * k), 0.0, 0.0]
                    name = f"{s}Hand{finger}{k}"
                    j.append(_joint(name, parent, offset, [x * 0.015, 0.0, 0.0] if k == 4 else None))
                    parent = name
        j += [
            _joint(s + "UpLeg", p + "Hips", C[side + "UpLeg"]),
            _joint(s + "Leg", s + "UpLeg", C[side + "Leg"]),
            _joint(s + "Foot", s + "Leg", C[side + "Foot"]),
            _joint(s + "ToeBase", s + "Foot", C[side + "ToeBase"]),
            _joint(s + "Toe_End", s + "ToeBase", TIP[side + "ToeBase"], [0.0, 0.0, 0.01]),
        ]
    hand_index = "{S}HandMiddle1" if fingers else "{S}Hand" + END
    roles = _roles(
        {"Hips": "Hips", "{S}UpLeg": "{S}UpLeg", "{S}Leg": "{S}Leg", "{S}Foot": "{S}Foot", "{S}ToeBase": "{S}ToeBase",
         "Spine": "Spine1", "Spine1": "Spine2", "Neck1": "Neck", "Head": "Head", "{S}Arm": "{S}Arm",
         "{S}ForeArm": "{S}ForeArm", "{S}Hand": "{S}Hand", "{S}HandIndex1": hand_index},
        prefix,
    )  # fmt: skip
    return Rig("mixamo", unit, "XYZ", tuple(j), roles)


def cmu_3dsmax() -> Rig:
    """CMU's 3ds Max release: ASF joints renamed (LeftHip = femur, LeftShoulder = humerus); CMU units."""
    j = [
        _joint("Hips", None, [0.0, 0.95, 0.0]),
        _joint("lowerback", "Hips", 0.1 * C["Spine"]),
        _joint("Chest", "lowerback", 0.9 * C["Spine"]),
        _joint("Chest2", "Chest", C["Spine1"]),
        _joint("lowerneck", "Chest2", 0.5 * C["Neck1"]),
        _joint("Neck", "lowerneck", 0.5 * C["Neck1"]),
        _joint("Head", "Neck", C["Head"], TIP["Head"]),
    ]
    for side, x in SIDES:
        arm = C[side + "Arm"]
        s = side[0]
        j += [
            _joint(side + "Collar", "Chest2", arm * [0.3, 1.0, 1.0]),
            _joint(side + "Shoulder", side + "Collar", arm * [0.7, 0.0, 0.0]),
            _joint(side + "Elbow", side + "Shoulder", C[side + "ForeArm"]),
            _joint(side + "Wrist", side + "Elbow", C[side + "Hand"]),
            _joint(s.lower() + "hand", side + "Wrist", 0.4 * C[side + "HandIndex1"]),
            _joint(s + "Fingers", s.lower() + "hand", 0.6 * C[side + "HandIndex1"], TIP[side + "HandIndex1"]),
            _joint(s + "Thumb", s.lower() + "hand", [x * 0.02, 0.0, 0.02], [x * 0.02, 0.0, 0.02]),
            _joint(s + "HipJoint", "Hips", [0.0, 0.0, 0.0]),
            _joint(side + "Hip", s + "HipJoint", C[side + "UpLeg"]),
            _joint(side + "Knee", side + "Hip", C[side + "Leg"]),
            _joint(side + "Ankle", side + "Knee", C[side + "Foot"]),
            _joint(side + "Toe", side + "Ankle", C[side + "ToeBase"], TIP[side + "ToeBase"]),
        ]
    roles = _roles(
        {"Hips": "Hips", "{S}UpLeg": "{S}Hip", "{S}Leg": "{S}Knee", "{S}Foot": "{S}Ankle", "{S}ToeBase": "{S}Toe",
         "Spine": "Chest", "Spine1": "Chest2", "Neck1": "Neck", "Head": "Head", "{S}Arm": "{S}Shoulder",
         "{S}ForeArm": "{S}Elbow", "{S}Hand": "{S}Wrist", "{S}HandIndex1": "{L}Fingers"}
    )  # fmt: skip
    return Rig("cmu_3dsmax", 1.0 / CMU_UNIT_M, "ZXY", tuple(j), roles)


def biovision_19j() -> Rig:
    """The classic BioVision / MotionBuilder 19-joint rig: no toes, no fingers (End Sites); inches."""
    j = [
        _joint("Hips", None, [0.0, 0.95, 0.0]),
        _joint("Chest", "Hips", C["Spine"]),
        _joint("Chest2", "Chest", C["Spine1"]),
        _joint("Neck", "Chest2", C["Neck1"]),
        _joint("Head", "Neck", C["Head"], TIP["Head"]),
    ]
    for side, _ in SIDES:
        arm = C[side + "Arm"]
        j += [
            _joint(side + "Collar", "Chest2", arm * [0.3, 1.0, 1.0]),
            _joint(side + "Shoulder", side + "Collar", arm * [0.7, 0.0, 0.0]),
            _joint(side + "Elbow", side + "Shoulder", C[side + "ForeArm"]),
            _joint(side + "Wrist", side + "Elbow", C[side + "Hand"], C[side + "HandIndex1"]),
            _joint(side + "Hip", "Hips", C[side + "UpLeg"]),
            _joint(side + "Knee", side + "Hip", C[side + "Leg"]),
            _joint(side + "Ankle", side + "Knee", C[side + "Foot"], C[side + "ToeBase"]),
        ]
    roles = _roles(
        {"Hips": "Hips", "{S}UpLeg": "{S}Hip", "{S}Leg": "{S}Knee", "{S}Foot": "{S}Ankle",
         "{S}ToeBase": "{S}Ankle" + END, "Spine": "Chest", "Spine1": "Chest2", "Neck1": "Neck", "Head": "Head",
         "{S}Arm": "{S}Shoulder", "{S}ForeArm": "{S}Elbow", "{S}Hand": "{S}Wrist", "{S}HandIndex1": "{S}Wrist" + END}
    )  # fmt: skip
    return Rig("biovision_19j", 1.0 / 0.0254, "ZXY", tuple(j), roles)


def _walk_angles(canon: str, t: np.ndarray) -> np.ndarray:
    """(T, 3) X, Y, Z degrees of a walk at one stride per second for a canonical joint's rig joint."""
    w = 2.0 * np.pi * t
    x = 1.0 if canon.startswith("Left") else -1.0
    zero = np.zeros_like(t)
    part = canon.removeprefix("Left").removeprefix("Right")
    table = {
        "Hips": (4.0 * np.sin(2 * w), 10.0 + 6.0 * np.sin(w), 3.0 * np.cos(w)),
        "UpLeg": (-25.0 * x * np.sin(w), zero, zero + 4.0 * x),
        "Leg": (5.0 + 30.0 * (1.0 + np.sin(w + x + 1.0)) / 2.0, zero, zero),
        "Foot": (8.0 * x * np.sin(w), 3.0 * x + zero, zero),
        "ToeBase": (-10.0 * np.maximum(0.0, x * np.sin(w)), zero, zero),
        "Spine": (zero + 3.0, 5.0 * np.sin(w), zero),
        "Spine1": (zero + 2.0, -4.0 * np.sin(w), 1.5 * np.cos(w)),
        "Neck1": (zero - 5.0, 2.0 * np.sin(w), zero),
        "Head": (zero + 4.0, 6.0 * np.sin(w), zero),
        "Arm": (20.0 * x * np.sin(w), zero, -70.0 * x + 3.0 * np.cos(w)),
        "ForeArm": (zero, 15.0 * x + 10.0 * np.sin(w), zero),
        "Hand": (zero, zero, 10.0 * np.sin(w)),
        "HandIndex1": (zero + 12.0, zero, zero),
    }
    return np.stack(table[part], axis=-1)


def _bvh_text(rig: Rig, jitter: int | None = None) -> str:
    """The rig as BVH: a few walking frames at 30 fps. Joints that play no canonical role stay unrotated
    unless ``jitter`` (a seed), which also scales every offset by 0.8-1.25 per axis."""
    rng = np.random.default_rng(jitter)
    offsets = {name: off for name, _, off, _ in rig.joints}
    if jitter is not None:
        offsets = {name: off * rng.uniform(0.8, 1.25, 3) for name, off in offsets.items()}
    children: dict[str | None, list[str]] = {}
    ends = {name: end for name, _, _, end in rig.joints}
    for name, parent, _, _ in rig.joints:
        children.setdefault(parent, []).append(name)
    role = {v: c for c, v in rig.roles.items() if not v.endswith(END)}
    t = np.arange(FRAMES) / FPS
    rot = " ".join(f"{axis}rotation" for axis in rig.order)
    lines, columns = ["HIERARCHY"], []

    def write(name: str, depth: int) -> None:
        pad = "  " * depth
        kind = "ROOT" if depth == 0 else "JOINT"
        off = " ".join(f"{v * rig.unit:.6f}" for v in offsets[name])
        chans = f"CHANNELS 6 Xposition Yposition Zposition {rot}" if depth == 0 else f"CHANNELS 3 {rot}"
        lines.extend([f"{pad}{kind} {name}", f"{pad}{{", f"{pad}  OFFSET {off}", f"{pad}  {chans}"])
        if name in role:
            xyz = _walk_angles(role[name], t)
        elif jitter is not None:
            xyz = rng.normal(0.0, 8.0, 3) + 5.0 * np.sin(2.0 * np.pi * t[:, None] + rng.uniform(0, 6, 3))
        else:
            xyz = np.zeros((FRAMES, 3))
        if depth == 0:
            position = np.stack([0.02 * np.sin(2 * np.pi * t), 0.95 + 0.02 * np.cos(4 * np.pi * t), 1.3 * t], -1)
            columns.append(position * rig.unit)
        columns.append(xyz[:, ["XYZ".index(axis) for axis in rig.order]])
        for child in children.get(name, []):
            write(child, depth + 1)
        if ends[name] is not None:
            end = " ".join(f"{v * rig.unit:.6f}" for v in ends[name])
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {end}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    write(children[None][0], 0)
    values = np.concatenate(columns, axis=1)
    lines += ["MOTION", f"Frames: {FRAMES}", f"Frame Time: {1.0 / FPS:.7f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return "\n".join(lines) + "\n"


def _write(tmp_path: Path, rig: Rig, name: str = "clip", jitter: int | None = None) -> Path:
    path = tmp_path / f"{name}.bvh"
    path.write_text(_bvh_text(rig, jitter))
    return path


def _source_points(motion, roles: dict[str, str]) -> np.ndarray:
    """Source FK positions (T, 21, 3), in file units, of the joints or End Sites the roles name."""
    skel = motion.skeleton
    positions, global_q = forward_kinematics(skel, motion.rotations(), motion.translations)
    ends = end_site_positions(skel, positions, global_q)
    cols = []
    for canon in CANONICAL_NAMES:
        value = roles[canon]
        if value.endswith(END):
            cols.append(ends[skel.index(value[: -len(END)])])
        else:
            cols.append(positions[:, skel.index(value)])
    return np.stack(cols, axis=1)


def _without(rig: Rig, name: str) -> Rig:
    """The rig with one joint spliced out: its children hang from its parent (offsets added)."""
    dropped = next(j for j in rig.joints if j[0] == name)
    joints = []
    for joint in rig.joints:
        if joint[0] == name:
            continue
        if joint[1] == name:
            joint = (joint[0], dropped[1], dropped[2] + joint[2], joint[3])
        joints.append(joint)
    if not any(j[1] == dropped[1] for j in joints):  # the parent became a leaf: it needs an End Site
        joints = [(n, p, o, dropped[2] if n == dropped[1] else e) for n, p, o, e in joints]
    return replace(rig, joints=tuple(joints))


RIGS = {
    "mixamo": mixamo,
    "mixamo_no_fingers": lambda: mixamo(fingers=False),
    "cmu_3dsmax": cmu_3dsmax,
    "biovision_19j": biovision_19j,
}
#: Metres per file unit the retarget must find (leg-length scaling): cm, CMU units, inches.
SCALES = {"mixamo": 0.01, "mixamo_no_fingers": 0.01, "cmu_3dsmax": CMU_UNIT_M, "biovision_19j": 0.0254}


@pytest.mark.parametrize("rig_name", list(RIGS))
def test_rig_detected_and_retargeted_exactly(tmp_path: Path, rig_name: str) -> None:
    rig = RIGS[rig_name]()
    motion = bvh.read(_write(tmp_path, rig))
    assert matching_families(motion.skeleton) == [rig.family]  # no other family steals it
    assert retarget.resolve_skeleton("auto", motion.skeleton) == (rig.family, rig.roles)

    res = retarget.retarget(motion, fps=FPS)
    assert res.family == rig.family and res.positions.shape == (FRAMES, 21, 3)
    assert res.scale == pytest.approx(SCALES[rig_name], rel=1e-6)  # offsets written to 6 decimals
    p = res.positions
    bones = np.linalg.norm(p[:, 1:] - p[:, CANONICAL.parents[1:]], axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(LENGTHS[1:], bones.shape), rtol=0, atol=1e-9)

    expected = _source_points(motion, rig.roles) * res.scale  # metres
    error_mm = 1000.0 * np.abs(p - expected).max()
    assert error_mm < 1e-3, f"{error_mm:.2e} mm"
    # The walk itself: hips 0.95 m up and 1.3 m/s forward; the left foot below the knee, in metres.
    np.testing.assert_allclose(p[:, 0, 1], 0.95 + 0.02 * np.cos(4 * np.pi * np.arange(FRAMES) / FPS), atol=1e-6)
    np.testing.assert_allclose(p[-1, 0, 2] - p[0, 0, 2], 1.3 * (FRAMES - 1) / FPS, atol=1e-6)
    assert np.all((p[:, 3, 1] < p[:, 2, 1]) & (p[:, 2, 1] < p[:, 0, 1]))  # left ankle below knee below hips


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig1:", "Character1:", ""])
def test_mixamo_with_any_prefix_or_none(tmp_path: Path, prefix: str) -> None:
    reference = retarget.retarget(bvh.read(_write(tmp_path, mixamo(), "reference")), fps=FPS)
    rig = mixamo(prefix)
    motion = bvh.read(_write(tmp_path, rig))
    assert motion.skeleton.names[:3] == (prefix + "Hips", prefix + "Spine", prefix + "Spine1")
    assert detect_family(motion.skeleton) == "mixamo"
    family, joint_map = retarget.resolve_skeleton("mixamo", motion.skeleton)
    assert family == "mixamo" and joint_map["Spine1"] == prefix + "Spine2"
    assert joint_map["LeftHandIndex1"] == prefix + "LeftHandMiddle1"
    res = retarget.retarget(motion, fps=FPS)
    np.testing.assert_allclose(res.positions, reference.positions, rtol=0, atol=1e-9)
    # A joint map written without prefixes finds the prefixed joints too.
    custom = retarget.retarget(motion, skeleton=dict(FAMILIES["mixamo"]), fps=FPS)
    assert custom.family == "custom"
    np.testing.assert_allclose(custom.positions, reference.positions, rtol=0, atol=1e-9)


def test_mixamo_units_do_not_matter(tmp_path: Path) -> None:
    """Mixamo BVH comes in cm (or m from some converters): the leg-length scale absorbs the unit."""
    in_cm = retarget.retarget(bvh.read(_write(tmp_path, mixamo(unit=100.0), "cm")), fps=FPS)
    in_m = retarget.retarget(bvh.read(_write(tmp_path, mixamo(unit=1.0), "m")), fps=FPS)
    assert in_cm.scale == pytest.approx(0.01, rel=1e-6) and in_m.scale == pytest.approx(1.0, rel=1e-5)
    # Files write 6 decimals: 1e-6 m in metres, 1e-8 m in cm; both far below a millimetre.
    np.testing.assert_allclose(in_m.positions, in_cm.positions, rtol=0, atol=5e-6)
    assert in_cm.positions[0, 0].tolist() == pytest.approx([0.0, 0.97, 0.0], abs=1e-6)


@pytest.mark.parametrize("rig_name", list(RIGS))
def test_other_proportions_keep_bone_directions(tmp_path: Path, rig_name: str) -> None:
    """Offsets scaled 0.8-1.25 per axis and every extra joint rotating: no longer a copy of the source,
    but every bone is canonical length and each bone below a one-child joint points as in the source."""
    rig = RIGS[rig_name]()
    motion = bvh.read(_write(tmp_path, rig, jitter=7))
    res = retarget.retarget(motion, fps=FPS)
    assert res.family == rig.family
    p = res.positions
    bones = np.linalg.norm(p[:, 1:] - p[:, CANONICAL.parents[1:]], axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(LENGTHS[1:], bones.shape), rtol=0, atol=1e-9)

    src = _source_points(motion, rig.roles)
    leg = sum(np.linalg.norm(src[:, a] - src[:, b], axis=-1) for a, b in ((1, 2), (2, 3), (5, 6), (6, 7))) / 2
    assert res.scale == pytest.approx(canonical_leg_length() / np.median(leg), rel=1e-12)
    src = src * res.scale
    np.testing.assert_allclose(0.5 * (p[:, 1] + p[:, 5]), 0.5 * (src[:, 1] + src[:, 5]), rtol=0, atol=1e-9)
    parents = CANONICAL.parents
    single = [c for c in range(1, 21) if len(CANONICAL.children(int(parents[c]))) == 1]
    assert [CANONICAL_NAMES[c] for c in single] == [
        "LeftLeg", "LeftFoot", "LeftToeBase", "RightLeg", "RightFoot", "RightToeBase", "Spine1", "Head",
        "LeftForeArm", "LeftHand", "LeftHandIndex1", "RightForeArm", "RightHand", "RightHandIndex1",
    ]  # fmt: skip
    for c in single:
        out = p[:, c] - p[:, parents[c]]
        want = src[:, c] - src[:, parents[c]]
        np.testing.assert_allclose(
            out / np.linalg.norm(out, axis=-1, keepdims=True),
            want / np.linalg.norm(want, axis=-1, keepdims=True),
            rtol=0, atol=1e-9, err_msg=CANONICAL_NAMES[c],
        )  # fmt: skip


def test_real_files_match_only_their_own_family(shared_mocap: Path) -> None:
    files = {
        "cmu_mb2010_31j": "cmu/mb2010/12_01.bvh",
        "cmu_m21": "styled/bfa_m21/ZOMBIE.bvh",
        "cmu_daz_friendly": "cmu/daz/85_02.bvh",
        "bandai_22j": "styled/bandai1/dataset-1_walk_normal_001.bvh",
        "iclone_cc_base": "cmu/iclone_cc/002_01.bvh",
    }
    for family, rel in files.items():
        assert matching_families(bvh.read(shared_mocap / rel).skeleton) == [family], rel


NEAR_MISSES = {
    # rig, joint spliced out -> closest family, canonical joints not found, how they were sought
    "mixamo toe": (mixamo, "mixamorig:LeftToeBase", "mixamo", ("LeftToeBase",), "LeftToeBase (as 'LeftToeBase')"),
    "mixamo middle finger": (
        mixamo, "mixamorig:RightHandMiddle1", "mixamo", ("RightHandIndex1",),
        "RightHandIndex1 (as 'RightHandMiddle1' or 'RightHand/end')",
    ),
    "cmu_3dsmax fingers": (cmu_3dsmax, "LFingers", "cmu_3dsmax", ("LeftHandIndex1",), "LeftHandIndex1 (as 'LFingers')"),
    "biovision chest2": (biovision_19j, "Chest2", "biovision_19j", ("Spine1",), "Spine1 (as 'Chest2')"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(NEAR_MISSES))
def test_near_miss_names_family_and_missing_joints(tmp_path: Path, case: str) -> None:
    make, dropped, family, missing, wanted = NEAR_MISSES[case]
    rig = _without(make(), dropped)
    path = _write(tmp_path, rig)
    motion = bvh.read(path)
    assert dropped not in motion.skeleton.names and len(motion.skeleton) == len(make().joints) - 1
    with pytest.raises(RetargetError) as info:
        detect_family(motion.skeleton)
    names = motion.skeleton.names
    assert str(info.value) == (
        f"skeleton of {len(names)} joints ({', '.join(names[:8])}, ...) matches no known family ({ALL_FAMILIES}); "
        f"the closest, {family}, finds {21 - len(missing)} of 21 canonical joints but lacks {len(missing)}: {wanted} "
        f"(names match with or without a 'prefix:'); {JOINT_MAP_HINT}"
    )
    assert info.value.missing == missing and info.value.closest == family
    with pytest.raises(RetargetError) as info:
        retarget.retarget(motion)
    assert str(info.value).startswith(f"{path}: skeleton of {len(names)} joints")
    assert info.value.missing == missing and info.value.closest == family
    # Naming the family gives the same joints in the retarget's own message.
    with pytest.raises(RetargetError, match=rf"canonical {wanted.replace('(', '.').replace(')', '.')} in joint map"):
        retarget.retarget(motion, skeleton=family)


def test_near_miss_exact_text_and_ambiguous_prefix(tmp_path: Path) -> None:
    # Two joints that are both 'Spine1' once prefixes are dropped: neither is taken.
    rig = mixamo()
    joints = tuple((("other:Spine1",) + j[1:]) if j[0] == "mixamorig:Spine" else j for j in rig.joints)
    joints = tuple((j[0], "other:Spine1") + j[2:] if j[1] == "mixamorig:Spine" else j for j in joints)
    motion = bvh.read(_write(tmp_path, replace(rig, joints=joints, roles={}), "two_prefixes"))
    with pytest.raises(RetargetError) as info:
        detect_family(motion.skeleton)
    assert str(info.value) == (
        "skeleton of 65 joints (mixamorig:Hips, other:Spine1, mixamorig:Spine1, mixamorig:Spine2, mixamorig:Neck, "
        "mixamorig:Head, mixamorig:HeadTop_End, mixamorig:LeftShoulder, ...) matches no known family "
        f"({ALL_FAMILIES}); the closest, mixamo, finds 20 of 21 canonical joints but lacks 1: Spine (as 'Spine1') "
        f"(names match with or without a 'prefix:'); {JOINT_MAP_HINT}"
    )


def test_far_from_every_family_names_none(tmp_path: Path) -> None:
    """An Unreal-style rig shares one name (Daz's 'head') with the families: no family is named."""
    names = {"mixamorig:Hips": "pelvis", "mixamorig:Spine": "spine_01", "mixamorig:Spine1": "spine_02",
             "mixamorig:Spine2": "spine_03", "mixamorig:Neck": "neck_01", "mixamorig:Head": "head",
             "mixamorig:HeadTop_End": "head_top"}  # fmt: skip
    rig = mixamo(fingers=False)
    rename = {**names, **{f"mixamorig:{s}{a}": f"{b}_{s[0].lower()}" for s, _ in SIDES
              for a, b in (("Shoulder", "clavicle"), ("Arm", "upperarm"), ("ForeArm", "lowerarm"), ("Hand", "hand"),
                           ("UpLeg", "thigh"), ("Leg", "calf"), ("Foot", "foot"), ("ToeBase", "ball"),
                           ("Toe_End", "ball_end"))}}  # fmt: skip
    joints = tuple((rename.get(n, n), rename.get(p, p), o, e) for n, p, o, e in rig.joints)
    motion = bvh.read(_write(tmp_path, replace(rig, joints=joints, roles={}), "unreal"))
    with pytest.raises(RetargetError) as info:
        detect_family(motion.skeleton)
    assert str(info.value) == (
        "skeleton of 25 joints (pelvis, spine_01, spine_02, spine_03, neck_01, head, head_top, "
        f"clavicle_l, ...) matches no known family ({ALL_FAMILIES}); no family finds more than 1 of the 21 "
        f"canonical joints; {JOINT_MAP_HINT}"
    )
    assert info.value.closest == "" and len(info.value.missing) == 20


def test_inspect_prints_family_or_near_miss(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for name, rig, line in (
        ("mixamo", mixamo("mixamorig1:"), "skeleton: mixamo"),
        ("cmu_3dsmax", cmu_3dsmax(), "skeleton: cmu_3dsmax"),
        ("biovision", biovision_19j(), "skeleton: biovision_19j"),
        ("no_toe", _without(mixamo(), "mixamorig:LeftToeBase"),
         "skeleton: unknown, closest mixamo, missing LeftToeBase (pass a joint map with --skeleton)"),
    ):  # fmt: skip
        assert cli.main(["inspect", str(_write(tmp_path, rig, name))]) == 0
        out = capsys.readouterr().out.splitlines()
        assert line in out, out
        assert f"frames:   {FRAMES}" in out


def test_rig_files_are_the_families_and_a_new_file_adds_one(tmp_path: Path, monkeypatch) -> None:
    """reslgan/mocap/rigs/<family>.yaml are joint maps (PyYAML); copying one with other names teaches a new rig."""
    for path in sorted(retarget.RIG_DIR.glob("*.yaml")):
        rig = retarget.load_rig(path)
        assert rig.joint_map == FAMILIES[path.stem] and list(rig.joint_map) == list(CANONICAL_NAMES)
    assert retarget.RIGS["mixamo"].alternatives["LeftHandIndex1"] == ("LeftHand" + END,)
    assert [n for n, r in retarget.RIGS.items() if r.root_channels_relative] == ["iclone_cc_base"]

    def renamed(name: str) -> str:
        return f"{name}_jnt"

    bio = biovision_19j()
    joints = tuple((renamed(n), None if p is None else renamed(p), o, e) for n, p, o, e in bio.joints)
    roles = {c: renamed(v.removesuffix(END)) + (END if v.endswith(END) else "") for c, v in bio.roles.items()}
    mine = replace(bio, family="studio_19j", joints=joints, roles=roles)
    motion = bvh.read(_write(tmp_path, mine))
    with pytest.raises(RetargetError, match="matches no known family"):
        detect_family(motion.skeleton)

    rigs = tmp_path / "rigs"
    shutil.copytree(retarget.RIG_DIR, rigs)
    (rigs / "studio_19j.yaml").write_text("priority: 50\n" + yaml.safe_dump(roles, sort_keys=False))
    monkeypatch.setattr(retarget, "RIG_DIR", rigs)
    loaded = retarget._load_rigs()
    monkeypatch.setattr(retarget, "RIGS", loaded)
    monkeypatch.setattr(retarget, "FAMILIES", {n: r.joint_map for n, r in loaded.items()})
    assert list(retarget.FAMILIES)[-1] == "studio_19j" and detect_family(motion.skeleton) == "studio_19j"
    res = retarget.retarget(motion, fps=FPS)
    reference = retarget.retarget(bvh.read(_write(tmp_path, bio, "bio")), fps=FPS)
    assert res.family == "studio_19j"
    np.testing.assert_allclose(res.positions, reference.positions, atol=1e-9)

    (rigs / "broken.yaml").write_text("priority: 1\nHips: Hips\n")
    monkeypatch.setattr(retarget, "RIG_DIR", rigs)
    with pytest.raises(RetargetError, match=r"broken\.yaml: bad joint map: missing canonical joint\(s\): LeftUpLeg"):
        retarget._load_rigs()
