# Rig family cmu_m21: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# 21-joint CMU cut (styled/bfa_m21): the hand has no finger joint, so LeftHandIndex1 is the hand's End
# Site (offset 0: the hand is kept in line with the forearm).
priority: 2          # ties between families that fit a skeleton equally well: lower first
Hips: Hips
LeftUpLeg: LeftUpLeg
LeftLeg: LeftLeg
LeftFoot: LeftFoot
LeftToeBase: LeftToeBase
RightUpLeg: RightUpLeg
RightLeg: RightLeg
RightFoot: RightFoot
RightToeBase: RightToeBase
Spine: Spine
Spine1: Spine1
Neck1: Neck1
Head: Head
LeftArm: LeftArm
LeftForeArm: LeftForeArm
LeftHand: LeftHand
LeftHandIndex1: LeftHand/end
RightArm: RightArm
RightForeArm: RightForeArm
RightHand: RightHand
RightHandIndex1: RightHand/end
