# Joint map: how a source BVH skeleton maps onto reslgan's canonical 21-joint skeleton.
#
# Use it for a skeleton that `reslgan inspect FILE` reports as unknown:
#   reslgan features FILE.bvh --skeleton my-joint-map.yaml -o out.npz
# or, in the workflow config, as the `skeleton` of a source (a path relative to the config).
#
# Rules (checked by reslgan.mocap.retarget.load_joint_map):
#   - exactly these 21 keys, the canonical joint names; no others;
#   - each value is a joint name of the source BVH (ROOT/JOINT name, case-sensitive),
#     or "<joint>/end" for the End Site below that joint (e.g. a hand or toe tip);
#   - only joint *positions* are used: the source is run through its own forward kinematics, the
#     mapped positions are scaled by leg length (hip -> knee -> ankle) and fitted onto the canonical
#     skeleton. Rest poses, joint orientations, twist bones and extra joints do not matter.
#   - Pick for each canonical joint the source joint at the same place on the body:
#       Hips: the pelvis joint (the root trajectory follows the midpoint of the two hip joints);
#       Spine1: the joint the arms (clavicles) and the neck branch from; Neck1: the neck base;
#       <Side>Arm: the shoulder joint (upper arm), not the clavicle;
#       <Side>HandIndex1: a point ahead of the wrist in line with the hand (finger base or hand
#         End Site); if it coincides with the hand, the hand is kept straight in line with the forearm.
#   - Y-up data is used as is; Z-up data (head above hips along +Z) is turned to Y-up.
#
# This example is the built-in map of the Bandai-Namco-Research motion datasets (family
# "bandai_22j"); retargeting a Bandai file with it gives the same result as skeleton "auto".

Hips: Hips
LeftUpLeg: UpperLeg_L
LeftLeg: LowerLeg_L
LeftFoot: Foot_L
LeftToeBase: Toes_L
RightUpLeg: UpperLeg_R
RightLeg: LowerLeg_R
RightFoot: Foot_R
RightToeBase: Toes_R
Spine: Spine
Spine1: Chest
Neck1: Neck
Head: Head
LeftArm: UpperArm_L
LeftForeArm: LowerArm_L
LeftHand: Hand_L
LeftHandIndex1: Hand_L/end   # Bandai has no finger joints; this End Site has offset 0 0 0
RightArm: UpperArm_R
RightForeArm: LowerArm_R
RightHand: Hand_R
RightHandIndex1: Hand_R/end
