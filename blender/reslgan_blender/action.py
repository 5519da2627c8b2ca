"""Blender's side of the add-on: an armature's action read as a ``reslgan.mocap.motion.Motion``, and one written back.

Everything else the add-on does is the package's own Python API (``reslgan.stylize_motion``), so a rig is
mapped, stylised and written back exactly as ``reslgan stylize`` does for a BVH file.

Reading evaluates the action frame by frame (``scene.frame_set``) and takes every pose bone's armature-space
matrix, so constraints, drivers and any rotation mode are seen as Blender plays them. In the Motion, in BVH
axes (Y up: Blender's (x, y, z) is (x, z, -y), the axes Blender's BVH importer maps from), a joint is a bone's
head, its rest offset the rest heads' difference, its rotation the bone's world rotation from rest; a leaf
bone's tail is its End Site, except the 0.1-unit +Y tail Blender's BVH importer gives a zero-length End Site,
which is read back as zero (so an imported BVH reads as the file does).

Writing computes each bone's pose basis (location and rotation, in its own rotation mode) from the stylised
Motion's FK, frame by frame, into a new action; the original action is never changed.
"""

from __future__ import annotations

import numpy as np

#: Blender world (Z up) -> BVH axes (Y up): (x, y, z) -> (x, z, -y).
TO_BVH = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

#: |Euler angle| below this (degrees) is float32 noise of an exact zero (a T-pose frame's root): read as 0.
_ZERO_DEG = 1e-4


def _bones_parents_first(obj) -> list:
    """The armature's bones ordered so that every parent comes before its children (BVH order)."""
    order, placed = [], set()
    bones = list(obj.data.bones)
    while len(order) < len(bones):
        for bone in bones:
            if bone.name not in placed and (bone.parent is None or bone.parent.name in placed):
                order.append(bone)
                placed.add(bone.name)
    return order


def _orthonormal(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of matrices whose columns may be scaled (bone or object scale)."""
    u, _, vt = np.linalg.svd(m)
    return u @ vt


def frame_range(action) -> tuple[int, int]:
    first, last = action.frame_range
    return int(round(first)), int(round(last))


def scene_rate(scene) -> float:
    return scene.render.fps / scene.render.fps_base


def read_action(scene, obj, action):
    """The armature ``obj`` playing ``action`` over its frame range, as a Motion at the scene's frame rate."""
    from reslgan.mocap.motion import Motion
    from reslgan.mocap.rotations import matrix_to_quat, quat_to_euler
    from reslgan.mocap.skeleton import Skeleton

    bones = _bones_parents_first(obj)
    names = [b.name for b in bones]
    index = {n: k for k, n in enumerate(names)}
    parents = np.array([-1 if b.parent is None else index[b.parent.name] for b in bones], dtype=np.int64)
    world = np.array(obj.matrix_world)
    rest = world @ np.array([np.array(b.matrix_local) for b in bones])  # (J, 4, 4) world rest
    first, last = frame_range(action)
    pose_bones = [obj.pose.bones[n] for n in names]
    current, saved = scene.frame_current, obj.animation_data.action
    obj.animation_data.action = action
    posed = []
    try:
        for frame in range(first, last + 1):
            scene.frame_set(frame)
            posed.append([np.array(pb.matrix) for pb in pose_bones])
    finally:
        obj.animation_data.action = saved
        scene.frame_set(current)
    posed = world @ np.array(posed)  # (T, J, 4, 4) world

    rest_heads = rest[:, :3, 3] @ TO_BVH.T
    offsets = rest_heads - np.where(parents[:, None] >= 0, rest_heads[np.maximum(parents, 0)], 0.0)
    ends = {}
    for k, bone in enumerate(bones):
        if not bone.children:
            tail = (world @ np.append(np.array(bone.tail_local), 1.0))[:3] @ TO_BVH.T
            end = tail - rest_heads[k]
            scale = max(np.abs(offsets).max(), 1e-9)
            ends[k] = np.zeros(3) if np.allclose(end, [0.0, 0.1, 0.0], atol=1e-5 * scale) else end
    rest_rot = _orthonormal(rest[:, :3, :3])
    posed_rot = _orthonormal(posed[..., :3, :3])
    global_rot = TO_BVH @ posed_rot @ np.swapaxes(rest_rot, -1, -2) @ TO_BVH.T  # (T, J, 3, 3) from rest
    heads = posed[..., :3, 3] @ TO_BVH.T
    parent_rot = np.where(parents[None, :, None, None] >= 0, global_rot[:, np.maximum(parents, 0)], np.eye(3))
    local = np.swapaxes(parent_rot, -1, -2) @ global_rot
    translations = heads - np.where(parents[None, :, None] >= 0, heads[:, np.maximum(parents, 0)], 0.0)
    translations = (np.swapaxes(parent_rot, -1, -2) @ translations[..., None])[..., 0]
    euler = quat_to_euler(matrix_to_quat(local), "ZYX")
    euler[np.abs(euler) < _ZERO_DEG] = 0.0
    # every bone can move in Blender, so every joint gets position channels: the hips then carry the path, as
    # they do in a BVH with positions on every joint (Bandai), and a root bone above them stays where it is
    channels = (("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"),) * len(bones)
    skeleton = Skeleton(tuple(names), parents, offsets, ends)
    return Motion(skeleton, channels, ("ZYX",) * len(bones), euler, translations, scene_rate(scene),
                  f"{obj.name} ({action.name})")  # fmt: skip


def write_action(obj, motion, name: str, first_frame: int):
    """A new action ``name`` (frames from ``first_frame``) in which ``obj``'s bones play ``motion`` (a Motion on
    the rig ``read_action`` read from ``obj``), keyed every frame in each bone's own rotation mode."""
    import bpy
    from mathutils import Matrix

    from reslgan.mocap.kinematics import forward_kinematics
    from reslgan.mocap.rotations import quat_to_matrix

    bones = [obj.data.bones[n] for n in motion.skeleton.names]
    world = np.array(obj.matrix_world)
    scale = np.cbrt(abs(np.linalg.det(world[:3, :3])))
    world_rot = world[:3, :3] / scale
    rest_local = np.array([np.array(b.matrix_local) for b in bones])  # armature space
    rest_rot = _orthonormal((world @ rest_local)[:, :3, :3])
    positions, global_q = forward_kinematics(motion.skeleton, motion.rotations(), motion.translations)
    posed_rot = TO_BVH.T @ quat_to_matrix(global_q) @ TO_BVH @ rest_rot  # world rotation of each bone
    heads = positions @ TO_BVH  # BVH axes -> Blender world
    arm = np.zeros((*positions.shape[:2], 4, 4))
    arm[..., :3, :3] = world_rot.T @ posed_rot  # armature space
    arm[..., :3, 3] = ((heads - world[:3, 3]) @ world_rot) / scale
    arm[..., 3, 3] = 1.0
    parents = motion.skeleton.parents
    basis = np.linalg.inv(rest_local)[None] @ arm  # root: B^-1 P
    child = parents >= 0
    basis[:, child] = (np.linalg.inv(rest_local[child]) @ rest_local[parents[child]])[None] @ \
        np.linalg.inv(arm[:, parents[child]]) @ arm[:, child]  # fmt: skip

    action = bpy.data.actions.new(name)
    fcurves = _fcurves(obj, action)
    frames = np.arange(len(basis), dtype=np.float64) + first_frame
    for j, bone in enumerate(bones):
        pb = obj.pose.bones[bone.name]
        path = f'pose.bones["{bone.name}"]'
        values = {"location": basis[:, j, :3, 3]}
        prop, rotations = _rotation_keys(pb.rotation_mode, basis[:, j, :3, :3], Matrix)
        values[prop] = rotations
        values["scale"] = np.ones((len(basis), 3))
        for prop, data in values.items():
            for i in range(data.shape[1]):
                fc = fcurves(f"{path}.{prop}", i, bone.name)
                fc.keyframe_points.add(len(frames))
                fc.keyframe_points.foreach_set("co", np.column_stack([frames, data[:, i]]).ravel().tolist())
                fc.keyframe_points.foreach_set("interpolation", [1] * len(frames))  # LINEAR
                fc.update()
    return action


def _rotation_keys(mode: str, rotations: np.ndarray, matrix) -> tuple[str, np.ndarray]:
    """The pose property and its values (T, 3 or 4) for rotation matrices (T, 3, 3) in a bone's rotation mode:
    quaternions kept on one hemisphere, Euler angles continuous from frame to frame (mathutils' compat)."""
    out, previous = [], None
    for m in rotations:
        q = matrix(m.tolist()).to_quaternion()
        if mode == "QUATERNION":
            if previous is not None and q.dot(previous) < 0:
                q.negate()
            out.append(tuple(q))
            previous = q
        elif mode == "AXIS_ANGLE":
            axis, angle = q.to_axis_angle()
            out.append((angle, *axis))
        else:
            previous = q.to_euler(mode) if previous is None else q.to_euler(mode, previous)
            out.append(tuple(previous))
    prop = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(mode, "rotation_euler")
    return prop, np.array(out)


def _fcurves(obj, action):
    """``new(data_path, index, group)`` for ``action`` assigned to ``obj``: the channelbag of its slot (Blender
    4.4+ slotted actions), else the action's own F-curves (4.2, 4.3)."""
    if obj.animation_data is None:
        obj.animation_data_create()
    if hasattr(action, "slots"):
        from bpy_extras import anim_utils

        slot = action.slots.new(id_type="OBJECT", name=obj.name)
        obj.animation_data.action = action
        obj.animation_data.action_slot = slot
        bag = anim_utils.action_ensure_channelbag_for_slot(action, slot)
        return lambda path, index, group: bag.fcurves.new(path, index=index, group_name=group)
    obj.animation_data.action = action
    return lambda path, index, group: action.fcurves.new(path, index=index, action_group=group)
