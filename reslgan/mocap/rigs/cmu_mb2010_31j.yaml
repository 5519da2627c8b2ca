# Rig family cmu_mb2010_31j: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# CMU MotionBuilder 2010 release (cmu/mb2010, xia_cmu31 in ../shared/mocap): the same names as the
# canonical skeleton; frame 0 of MB-2010 is a T-pose (dropped).
priority: 1          # ties between families that fit a skeleton equally well: lower first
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
LeftHandIndex1: LeftHandIndex1
RightArm: RightArm
RightForeArm: RightForeArm
RightHand: RightHand
RightHandIndex1: RightHandIndex1
