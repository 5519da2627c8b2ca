# Rig family bandai_22j: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# Bandai-Namco-Research motion datasets (styled/bandai1, bandai2): 6 channels per joint, joint_Root
# above Hips; centimetres. No finger joints: the hand's End Site (offset 0 0 0) is the hand index.
priority: 4          # ties between families that fit a skeleton equally well: lower first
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
LeftHandIndex1: Hand_L/end
RightArm: UpperArm_R
RightForeArm: LowerArm_R
RightHand: Hand_R
RightHandIndex1: Hand_R/end
