# Rig family iclone_cc_base: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# iClone Character Creator base rig (cmu/iclone_cc): 100/101 joints; the root's position channels
# are offsets from its rest OFFSET (root_channels: relative). Hand index = the middle-finger base.
priority: 5          # ties between families that fit a skeleton equally well: lower first
root_channels: relative  # the root's position channels are offsets from its rest OFFSET
Hips: CC_Base_Hip
LeftUpLeg: CC_Base_L_Thigh
LeftLeg: CC_Base_L_Calf
LeftFoot: CC_Base_L_Foot
LeftToeBase: CC_Base_L_ToeBase
RightUpLeg: CC_Base_R_Thigh
RightLeg: CC_Base_R_Calf
RightFoot: CC_Base_R_Foot
RightToeBase: CC_Base_R_ToeBase
Spine: CC_Base_Spine01
Spine1: CC_Base_Spine02
Neck1: CC_Base_NeckTwist01
Head: CC_Base_Head
LeftArm: CC_Base_L_Upperarm
LeftForeArm: CC_Base_L_Forearm
LeftHand: CC_Base_L_Hand
LeftHandIndex1: CC_Base_L_Mid1
RightArm: CC_Base_R_Upperarm
RightForeArm: CC_Base_R_Forearm
RightHand: CC_Base_R_Hand
RightHandIndex1: CC_Base_R_Mid1
