"""Retargeting: any supported mocap skeleton -> joint positions on the canonical 21-joint skeleton.

Why positions: the source skeletons disagree on rest poses, joint orientations and bone lengths
(CMU T-pose with splayed legs, Bandai bones along local X, iClone Z-up root), but they agree on where
the joints are in the world. So the source is run through its own FK, the 21 canonical joints are
picked out by a joint map, scaled by leg length, and fitted onto ``CANONICAL`` by IK, which keeps the
bone directions and gives every bone exactly its canonical length.

Families, detected from joint names: one joint map per file in ``reslgan/mocap/rigs`` (``<family>.yaml``, the
format users write, see docs/joint_map_example.yaml), so adding a rig is adding a file. World Y up,
right-handed, character's left on +X when facing +Z, so no axis or facing change is needed. The
first five are verified on every file of /work/shared/mocap; the last three have no files there and
are verified on BVH files written with their names, hierarchies and units by tests/test_rigs.py:

================== ====================== ===================================================
family             folder                 notes
================== ====================== ===================================================
cmu_mb2010_31j     cmu/mb2010, xia_cmu31  same names as CANONICAL; frame 0 of MB-2010 is a T-pose
cmu_m21            styled/bfa_m21         21-joint CMU cut; hand index = LeftHand End Site (zero)
cmu_daz_friendly   cmu/daz                hip/abdomen/chest/neck/head; toe = lFoot End Site
bandai_22j         styled/bandai1, 2      6 channels per joint, joint_Root above Hips; cm
iclone_cc_base     cmu/iclone_cc          100/101 joints; root OFFSET is added to its positions
mixamo             (none)                 mixamorig:Hips ...; Spine = Spine1, Spine1 = Spine2 (arms
                                          and neck branch), Neck1 = Neck; hand index =
                                          LeftHandMiddle1, else the LeftHand End Site; cm
cmu_3dsmax         (none)                 CMU 3ds Max release: LeftHip = thigh, LeftShoulder =
                                          upper arm, Chest/Chest2 = upperback/thorax, Neck =
                                          upper neck, LFingers = hand index; CMU units
biovision_19j      (none)                 BioVision / MotionBuilder 19 joints, no toes or
                                          fingers: toe = LeftAnkle End Site, hand index =
                                          LeftWrist End Site
================== ====================== ===================================================

Joint names match with or without a namespace prefix (``mixamorig:``, ``mixamorig1:``,
``Character1:``; everything up to the last ``:``), for the families and for joint maps alike: an
exact name wins, else the one joint whose name without its prefix is the wanted one. No file of
these rigs matches two families (tests check it). If a skeleton satisfied two, or nearly matched two
equally (``detect_family`` then names the closest), the arms branching at the map's Spine1 decides,
then more distinct source joints (fewer End Sites), then the order of ``FAMILIES`` (the files' ``priority``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from reslgan.mocap.kinematics import end_site_positions, forward_kinematics, inverse_kinematics, resample
from reslgan.mocap.motion import Motion
from reslgan.mocap.rotations import quat_to_matrix
from reslgan.mocap.skeleton import CANONICAL, CANONICAL_NAMES, Skeleton, canonical_leg_length

END = "/end"  # suffix of a joint-map value that names a joint's BVH End Site instead of the joint

JOINT_MAP_HINT = (
    "pass a joint map (canonical joint -> source joint or '<joint>/end'): `--skeleton joint-map.yaml` "
    "on the CLI, or the config key `skeleton` for this source (see docs/joint_map_example.yaml)"
)


class RetargetError(ValueError):
    """A skeleton that cannot be mapped onto the canonical one, or a bad joint map.

    ``missing`` lists the canonical joints that could not be found (empty for other problems).
    ``closest`` names the family a skeleton nearly matches (``detect_family``'s near miss), else "".
    """

    def __init__(self, message: str, missing: tuple[str, ...] = (), closest: str = "") -> None:
        super().__init__(message)
        self.missing = tuple(missing)
        self.closest = closest

    def __reduce__(self):  # keep ``missing`` and ``closest`` across pickling (multiprocessing, snakemake)
        return (type(self), (str(self), self.missing, self.closest))


def validate_joint_map(data: object, origin: str = "<joint map>") -> dict[str, str]:
    """Check a joint map: exactly the 21 canonical names as keys, non-empty strings as values."""
    if not isinstance(data, dict):
        raise RetargetError(f"{origin}: a joint map must be a mapping canonical joint -> source joint")
    keys = {str(k) for k in data}
    missing = [n for n in CANONICAL_NAMES if n not in keys]
    unknown = sorted(keys - set(CANONICAL_NAMES))
    problems = []
    if missing:
        problems.append(f"missing canonical joint(s): {', '.join(missing)}")
    if unknown:
        problems.append(f"unknown key(s): {', '.join(unknown)} (canonical joints are {', '.join(CANONICAL_NAMES)})")
    bad = [str(k) for k, v in data.items() if not isinstance(v, str) or not v.strip() or v.strip() == END]
    if bad:
        problems.append(f"value(s) not a joint name (or '<joint>/end'): {', '.join(bad)}")
    if problems:
        raise RetargetError(f"{origin}: bad joint map: " + "; ".join(problems), missing=tuple(missing))
    return {name: data[name].strip() for name in CANONICAL_NAMES}


#: Where the built-in families live: one joint map per file, ``<family>.yaml`` (package data).
RIG_DIR = Path(__file__).resolve().parent / "rigs"

#: Keys a rig file may hold besides the 21 canonical joints: ``priority`` (ties between families that fit a
#: skeleton equally well: lower first; then the name) and ``root_channels`` (``relative``: the root's position
#: channels are offsets from its rest OFFSET, as in iClone files; default ``absolute``).
RIG_KEYS = ("priority", "root_channels")


@dataclass(frozen=True)
class Rig:
    """A built-in family: its joint map, the further source joints tried per canonical joint, its root channels."""

    name: str
    joint_map: dict[str, str]
    alternatives: dict[str, tuple[str, ...]]
    priority: int
    root_channels_relative: bool


def load_rig(path: str | os.PathLike) -> Rig:
    """Read a rig file: a joint map (docs/joint_map_example.yaml's format) plus ``RIG_KEYS``.

    A value may also be a list of source joints tried in turn (the first is the family's map; Mixamo rigs
    exported without fingers end the hand in an End Site). Why files: adding a rig is adding a file.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise RetargetError(f"{path}: cannot read rig file ({exc})".replace("\n", " ")) from None
    if not isinstance(data, dict):
        raise RetargetError(f"{path}: a rig file must be a mapping canonical joint -> source joint")
    meta = {k: data.pop(k) for k in RIG_KEYS if k in data}
    root = meta.get("root_channels", "absolute")
    if root not in ("absolute", "relative") or not isinstance(meta.get("priority", 0), int):
        raise RetargetError(f"{path}: root_channels must be absolute or relative and priority an integer")
    choices = {k: list(v) if isinstance(v, list) and v else [v] for k, v in data.items()}
    joint_map = validate_joint_map({k: v[0] for k, v in choices.items()}, str(path))
    alternatives = {}
    for canon, values in choices.items():
        if len(values) > 1:
            alternatives[str(canon)] = tuple(validate_joint_map({**joint_map, canon: v}, str(path))[canon]
                                             for v in values[1:])  # fmt: skip
    return Rig(path.stem, joint_map, alternatives, int(meta.get("priority", 0)), root == "relative")


def _load_rigs() -> dict[str, Rig]:
    rigs = [load_rig(path) for path in sorted(RIG_DIR.glob("*.yaml"))]
    return {rig.name: rig for rig in sorted(rigs, key=lambda r: (r.priority, r.name))}


#: The built-in families (``reslgan/mocap/rigs/*.yaml``), in tie-break order. Choices where no exact joint exists are
#: explained in each file's comments (hand index = a point ahead of the wrist in line with the hand, toe = an End
#: Site where a rig has no toe joint, Spine1 = where the arms and the neck branch).
RIGS: dict[str, Rig] = _load_rigs()

#: canonical joint -> source joint (or '<joint>/end'), per family.
FAMILIES: dict[str, dict[str, str]] = {name: rig.joint_map for name, rig in RIGS.items()}

#: Per family, canonical joint -> further source joints tried in turn when the one in FAMILIES is absent.
ALTERNATIVES: dict[str, dict[str, tuple[str, ...]]] = {name: rig.alternatives for name, rig in RIGS.items()
                                                      if rig.alternatives}  # fmt: skip

#: A skeleton that matches no family but finds at least this many of the 21 canonical joints in one
#: (a majority) is reported as a near miss of that family; below it no family is named.
NEAR_MISS_FOUND = 11

#: Families whose root position channels are offsets from the root's rest OFFSET, not absolute: the
#: iClone files that start at CC_Base_Hip have OFFSET 0 105.2 0 and position channels around y = 0.
_ROOT_CHANNELS_RELATIVE = frozenset(name for name, rig in RIGS.items() if rig.root_channels_relative)

_L_UP_LEG, _L_LEG, _L_FOOT = (CANONICAL.index(n) for n in ("LeftUpLeg", "LeftLeg", "LeftFoot"))
_R_UP_LEG, _R_LEG, _R_FOOT = (CANONICAL.index(n) for n in ("RightUpLeg", "RightLeg", "RightFoot"))
_HEAD = CANONICAL.index("Head")


@dataclass(frozen=True, eq=False)
class SourceRig:
    """A source clip as ``retarget`` read it, and how: what writing a result back on its rig needs
    (``reslgan.mocap.own_rig``). Source frame k is at time k / ``rate`` s; canonical world = scale * ``up`` @ the
    source's world; ``root_offset`` is added to the root's position channels to get its position (iClone
    files that start at CC_Base_Hip: its rest OFFSET; else zero)."""

    motion: Motion
    joint_map: dict[str, str]  # canonical joint -> source joint or '<joint>/end', in the file's spelling
    rate: float
    up: np.ndarray
    root_offset: np.ndarray


@dataclass(frozen=True)
class Retargeted:
    """A clip on ``CANONICAL``: positions (T, 21, 3) float64 metres at ``fps``.

    ``family`` is the source skeleton family (or ``custom`` / ``custom:<file>`` for a joint map);
    ``scale`` is metres per source unit (canonical leg length / source leg length); ``dropped_tpose``:
    ``load_canonical`` left out the file's T-pose frame 0; ``rig``: the source clip and how it was read (``SourceRig``).
    """

    positions: np.ndarray
    family: str
    fps: float
    scale: float
    dropped_tpose: bool = False
    rig: SourceRig | None = None


# ------------------------------------------------------------------------------------- joint maps


def missing_joints(skeleton: Skeleton, joint_map: dict[str, str]) -> list[str]:
    """Canonical joints whose mapped source joint (or End Site) the skeleton lacks."""
    names = set(skeleton.names)
    out = []
    for canon in CANONICAL_NAMES:
        value = joint_map[canon]
        if value.endswith(END):
            joint = value[: -len(END)]
            if joint not in names or skeleton.index(joint) not in skeleton.end_sites:
                out.append(canon)
        elif value not in names:
            out.append(canon)
    return out


def _unprefixed(name: str) -> str:
    """A joint name without its namespace prefix ('mixamorig1:LeftArm' -> 'LeftArm')."""
    return name.rsplit(":", 1)[-1]


def _bind(
    skeleton: Skeleton, joint_map: dict[str, str], alternatives: dict[str, tuple[str, ...]] | None = None
) -> tuple[dict[str, str], list[str]]:
    """The joint map in the skeleton's own spelling, and the canonical joints it cannot find.

    Why: files name the same rig with different prefixes (``mixamorig:``, ``Character1:``), so each
    value is looked up exactly, else as the only joint with that name after its prefix; then each of
    ``alternatives[canonical]`` in turn. A joint found twice without prefix (two characters in one
    file) counts as not found. Joints not found keep their first value, so messages say what was sought.
    """
    by_base: dict[str, list[str]] = {}
    for name in skeleton.names:
        by_base.setdefault(_unprefixed(name), []).append(name)
    names = set(skeleton.names)
    alternatives = alternatives or {}
    bound: dict[str, str] = {}
    missing = []
    for canon in CANONICAL_NAMES:
        for value in (joint_map[canon], *alternatives.get(canon, ())):
            joint, end = (value[: -len(END)], END) if value.endswith(END) else (value, "")
            hits = [joint] if joint in names else by_base.get(_unprefixed(joint), [])
            if len(hits) == 1 and (not end or skeleton.index(hits[0]) in skeleton.end_sites):
                bound[canon] = hits[0] + end
                break
        else:
            bound[canon] = joint_map[canon]
            missing.append(canon)
    return bound, missing


def _fits(skeleton: Skeleton) -> dict[str, tuple[dict[str, str], list[str]]]:
    """Every family's joint map bound to the skeleton: family -> (bound map, canonical joints not found)."""
    return {family: _bind(skeleton, joint_map, ALTERNATIVES.get(family)) for family, joint_map in FAMILIES.items()}


def _branches_at_spine1(skeleton: Skeleton, bound: dict[str, str], missing: list[str]) -> bool:
    """Whether the arms (and the neck) branch from the joint the map calls Spine1, as they do in every
    family; True when too few of those joints were found to tell.

    Why: names alone can tie. A Mixamo rig lacking one finger finds 20 canonical joints as Mixamo
    and also 20 as CMU MB-2010 (Spine, Spine1, Neck, LeftHandIndex1 exist in both), but in CMU's
    reading its Spine1 lies below the joint its arms branch from.
    """
    limbs = [c for c in ("LeftArm", "RightArm", "Neck1") if c not in missing]
    if "Spine1" in missing or len(limbs) < 2:
        return True
    chains = []
    for canon in limbs:
        j, chain = skeleton.index(bound[canon].removesuffix(END)), []
        while j >= 0:
            chain.append(j)
            j = int(skeleton.parents[j])
        chains.append(chain[::-1])  # root first
    common = [j for j, *rest in zip(*chains, strict=False) if all(r == j for r in rest)]  # chains never rejoin
    return common[-1] == skeleton.index(bound["Spine1"].removesuffix(END))


def _ranked(skeleton: Skeleton, fits: dict[str, tuple[dict[str, str], list[str]]]) -> list[str]:
    """Every family, best fit first: fewest canonical joints missing, then arms branching at Spine1,
    then more distinct source joints (fewer End Sites standing in for joints), then ``FAMILIES`` order."""

    def key(family: str) -> tuple[int, bool, int]:
        bound, missing = fits[family]
        distinct = len({v for v in bound.values() if not v.endswith(END)})
        return len(missing), not _branches_at_spine1(skeleton, bound, missing), -distinct

    return sorted(fits, key=key)  # stable: FAMILIES order breaks the remaining ties


def matching_families(skeleton: Skeleton) -> list[str]:
    """All families whose joint map the skeleton satisfies, the one ``detect_family`` picks first.

    Why public: a rig that matches two families is a detection hazard the tests can check for.
    """
    fits = _fits(skeleton)
    return [family for family in _ranked(skeleton, fits) if not fits[family][1]]


def _wanted(family: str, missing: list[str]) -> str:
    """'LeftHandIndex1 (as 'LeftHandMiddle1' or 'LeftHand/end'), ...' for a family's missing joints."""
    alternatives = ALTERNATIVES.get(family, {})
    return ", ".join(
        f"{canon} (as {' or '.join(repr(v) for v in (FAMILIES[family][canon], *alternatives.get(canon, ())))})"
        for canon in missing
    )


def detect_family(skeleton: Skeleton) -> str:
    """The family whose joint map the skeleton's joint names satisfy; RetargetError if none does.

    A near miss (``NEAR_MISS_FOUND`` or more canonical joints found in one family) names that family
    in the error and in its ``closest``, and lists the canonical joints not found in ``missing``.
    """
    fits = _fits(skeleton)
    closest = _ranked(skeleton, fits)[0]
    missing = fits[closest][1]
    if not missing:
        return closest
    found = len(CANONICAL_NAMES) - len(missing)
    shown = ", ".join(skeleton.names[:8]) + (", ..." if len(skeleton) > 8 else "")
    head = f"skeleton of {len(skeleton)} joints ({shown}) matches no known family ({', '.join(FAMILIES)})"
    if found >= NEAR_MISS_FOUND:
        raise RetargetError(
            f"{head}; the closest, {closest}, finds {found} of {len(CANONICAL_NAMES)} canonical joints but lacks "
            f"{len(missing)}: {_wanted(closest, missing)} (names match with or without a 'prefix:'); "
            f"{JOINT_MAP_HINT}",
            missing=tuple(missing),
            closest=closest,
        )
    raise RetargetError(
        f"{head}; no family finds more than {found} of the {len(CANONICAL_NAMES)} canonical joints; {JOINT_MAP_HINT}",
        missing=tuple(missing),
    )


def load_joint_map(path: str | os.PathLike) -> dict[str, str]:
    """Read a YAML joint map (canonical joint -> source joint name or '<joint>/end')."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RetargetError(f"{path}: cannot read joint map ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        reason = getattr(exc, "problem", None) or str(exc)
        raise RetargetError(f"{where}: joint map is not valid YAML: {reason}") from None
    return validate_joint_map(data, str(path))


def resolve_skeleton(spec: str | os.PathLike | dict, skeleton: Skeleton) -> tuple[str, dict[str, str]]:
    """(family, joint map) for ``spec``: 'auto', a family name, a joint-map YAML path, or a dict.

    The map's values are spelled as in ``skeleton`` (prefix and family alternatives resolved, see
    ``_bind``); values it lacks are left as given, for ``retarget`` to report.
    """
    if isinstance(spec, dict):
        return "custom", _bind(skeleton, validate_joint_map(spec))[0]
    spec_str = os.fspath(spec)
    if spec_str in ("", "auto") or spec_str in FAMILIES:
        family = detect_family(skeleton) if spec_str in ("", "auto") else spec_str
        return family, _bind(skeleton, FAMILIES[family], ALTERNATIVES.get(family))[0]
    path = Path(spec_str)
    if path.suffix.lower() in (".yaml", ".yml") or path.exists():
        return f"custom:{path.name}", _bind(skeleton, load_joint_map(path))[0]
    raise RetargetError(
        f"unknown skeleton {spec_str!r}: use 'auto', one of {', '.join(FAMILIES)}, or a joint-map .yaml path"
    )


# ------------------------------------------------------------------------------------- T-pose frame


def drop_tpose_frame(motion: Motion) -> Motion:
    """Drop a synthetic rest/T-pose frame 0 (Hahne's CMU BVH releases add one), else return the clip.

    Why this test: in MB-2010 frame 0 has integer angles (0 except legs +-21, neck/head -16/21/11,
    arms +-8 degrees) and in the Daz release a near-zero default pose; both have the root rotation
    exactly 0 and jump far (75-136 degrees at some joint) from frame 1, while real frames then move a
    few degrees per frame. Clips without it (Xia, m21, Bandai, iClone) have a non-zero root rotation
    or no such jump, and are returned unchanged.
    """
    if motion.n_frames < 3 or np.any(motion.euler[0, 0] != 0.0):
        return motion
    quats = motion.slice(0, 12).rotations()
    dot = np.abs(np.sum(quats[:-1] * quats[1:], axis=-1)).clip(max=1.0)
    step = np.degrees(2.0 * np.arccos(dot)).max(axis=1)  # largest joint rotation between frames k, k+1
    if step[0] > 20.0 and step[0] > 4.0 * np.median(step[1:]) + 1.0:
        return motion.slice(1)
    return motion


# ------------------------------------------------------------------------------------- retargeting


def nominal_rate(fps: float) -> float:
    """The whole-number rate a BVH frame rate stands for, when it is within 0.05 % of one.

    Why: files write the frame time rounded (``.0083333``, ``0.016667``), so 1 / Frame Time is
    120.0005 or 59.999; resampling from those to 120 or 60 would shift every frame by a fraction and
    drop the last one.
    """
    nearest = float(round(fps))
    return nearest if nearest > 0 and abs(fps - nearest) <= 5e-4 * nearest else float(fps)


def _sub_skeleton(skeleton: Skeleton, wanted: list[int]) -> tuple[np.ndarray, Skeleton]:
    """The wanted joints and all their ancestors, as (indices into skeleton, their own Skeleton)."""
    keep: set[int] = set()
    for j in wanted:
        while j >= 0 and j not in keep:
            keep.add(j)
            j = int(skeleton.parents[j])
    joints = np.array(sorted(keep), dtype=np.int64)
    position = {int(j): k for k, j in enumerate(joints)}
    parents = np.array([position.get(int(skeleton.parents[j]), -1) for j in joints], dtype=np.int64)
    ends = {position[j]: off for j, off in skeleton.end_sites.items() if j in position}
    names = tuple(skeleton.names[j] for j in joints)
    return joints, Skeleton(names, parents, skeleton.offsets[joints], ends)


#: Z up -> Y up: -90 degrees about X, (x, y, z) -> (x, z, -y).
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _up_axis(target: np.ndarray, origin: str) -> np.ndarray:
    """For joint maps of unknown skeletons: the rotation (3, 3) that turns the data Y-up (head above hips
    decides): identity for Y-up data, ``_Z_UP_TO_Y_UP`` for Z-up."""
    up = target[:, _HEAD] - target[:, 0]
    up = np.median(up / np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-12), axis=0)
    axis = int(np.argmax(np.abs(up)))
    if axis == 1 and up[1] > 0:
        return np.eye(3)
    if axis == 2 and up[2] > 0:
        return _Z_UP_TO_Y_UP
    raise RetargetError(f"{origin}: cannot tell the up axis (median head - hips direction {np.round(up, 2)})")


def retarget(
    motion: Motion,
    skeleton: str | os.PathLike | dict = "auto",
    fps: float = 60.0,
    fps_in: float | None = None,
) -> Retargeted:
    """Retarget a clip onto ``CANONICAL`` at ``fps`` (does not drop a T-pose frame: see drop_tpose_frame).

    skeleton: 'auto' (detect the family from joint names), a family name, a joint-map YAML path, or a
    joint-map dict. fps_in: the clip's true capture rate (default ``motion.fps``; pass 60 for the CMU
    trials captured at 60 fps whose BVH says 120); a rate within 0.05 % of a whole number is taken as
    that number (see ``nominal_rate``). Steps: resample the source's local rotations
    (slerp) and translations to ``fps``; source FK; pick the 21 joints; scale by canonical / source
    leg length (hip -> knee -> ankle); IK onto CANONICAL; place the root so the canonical hip joints'
    midpoint sits on the source's (the skeletons put the Hips joint at different heights above the
    hip joints, and this keeps the feet on the source's floor); FK. Returns those FK positions.
    """
    origin = motion.source or "<motion>"
    try:
        family, joint_map = resolve_skeleton(skeleton, motion.skeleton)
    except RetargetError as exc:
        raise RetargetError(f"{origin}: {exc}", exc.missing, exc.closest) from None
    missing = missing_joints(motion.skeleton, joint_map)
    if missing:
        if family in FAMILIES:
            wanted = _wanted(family, missing)
        else:
            wanted = ", ".join(f"{c} (as {joint_map[c]!r})" for c in missing)
        raise RetargetError(
            f"{origin}: skeleton has no joint for canonical {wanted} in joint map {family}; {JOINT_MAP_HINT}",
            missing=tuple(missing),
        )
    if motion.n_frames < 1:
        raise RetargetError(f"{origin}: clip has no frames")

    src = motion.skeleton
    mapped = [src.index(v[: -len(END)] if v.endswith(END) else v) for v in joint_map.values()]
    joints, sub = _sub_skeleton(src, mapped)
    where = {int(j): k for k, j in enumerate(joints)}
    sub_index = np.array([where[j] for j in mapped])

    quats = motion.rotations(joints)  # only the joints needed (iClone rigs have 100)
    translations = motion.translations[:, joints]
    root_offset = np.zeros(3)
    if family in _ROOT_CHANNELS_RELATIVE and any(c.endswith("position") for c in motion.channels[0]):
        root_offset = src.offsets[0].copy()
        translations = translations.copy()
        translations[:, 0] += root_offset
    quats, translations = resample(quats, translations, nominal_rate(fps_in or motion.fps), fps)

    positions, global_q = forward_kinematics(sub, quats, translations)
    target = positions[:, sub_index]
    ends = end_site_positions(sub, positions, global_q)
    for c, value in enumerate(joint_map.values()):
        if value.endswith(END):
            target[:, c] = ends[int(sub_index[c])]
    up = np.eye(3)
    if family.startswith("custom"):
        up = _up_axis(target, origin)
        target = target @ up.T

    leg = np.median(
        0.5
        * (
            np.linalg.norm(target[:, _L_UP_LEG] - target[:, _L_LEG], axis=-1)
            + np.linalg.norm(target[:, _L_LEG] - target[:, _L_FOOT], axis=-1)
            + np.linalg.norm(target[:, _R_UP_LEG] - target[:, _R_LEG], axis=-1)
            + np.linalg.norm(target[:, _R_LEG] - target[:, _R_FOOT], axis=-1)
        )
    )
    if not np.isfinite(leg) or leg <= 1e-9:
        raise RetargetError(f"{origin}: source legs have zero length (hip, knee and ankle coincide)")
    scale = canonical_leg_length() / leg
    target *= scale

    local, _ = inverse_kinematics(target)
    offsets = CANONICAL.offsets
    root_rot = quat_to_matrix(local[:, 0])
    hips_mid_rest = 0.5 * (offsets[_L_UP_LEG] + offsets[_R_UP_LEG])
    hips_mid = 0.5 * (target[:, _L_UP_LEG] + target[:, _R_UP_LEG])
    canon_t = np.broadcast_to(offsets, local.shape[:2] + (3,)).copy()
    canon_t[:, 0] = hips_mid - np.einsum("tab,b->ta", root_rot, hips_mid_rest)
    out, _ = forward_kinematics(CANONICAL, local, canon_t)
    rig = SourceRig(motion, joint_map, nominal_rate(fps_in or motion.fps), up, root_offset)
    return Retargeted(out, family, float(fps), float(scale), rig=rig)


def canonical_clip(
    motion: Motion, skeleton: str | os.PathLike | dict = "auto", fps: float = 60.0, fps_in: float | None = None,
) -> Retargeted:  # fmt: skip
    """A clip on the canonical skeleton at ``fps``: drop a T-pose frame 0, retarget; fewer than two frames after
    resampling is a RetargetError naming the clip's source."""
    from dataclasses import replace

    cleaned = drop_tpose_frame(motion)
    result = retarget(cleaned, skeleton=skeleton, fps=fps, fps_in=fps_in)
    if len(result.positions) < 2:
        raise RetargetError(f"{motion.source or '<motion>'}: only {len(result.positions)} frame(s) at {fps:g} fps; "
                            "need at least 2")  # fmt: skip
    return replace(result, dropped_tpose=cleaned.n_frames != motion.n_frames)


def load_canonical(
    path: str | os.PathLike, skeleton: str | os.PathLike | dict = "auto", fps: float = 60.0,
    fps_in: float | None = None,
) -> Retargeted:  # fmt: skip
    """A BVH file on the canonical skeleton at ``fps``: read, then ``canonical_clip``.

    The one way a file becomes canonical positions, for the data stage, ``reslgan features`` and
    ``reslgan stylize``. Raises BVHError (unreadable file, with path:line) or RetargetError.
    """
    from reslgan.mocap import bvh

    return canonical_clip(bvh.read(path), skeleton, fps, fps_in)
