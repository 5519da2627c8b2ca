"""Motion capture in and out: BVH files, clips, skeletons, rotations, kinematics, and the retarget onto the
canonical skeleton and back onto a source rig (``own_rig``). Imports nothing else of reslgan but ``common``.
"""
