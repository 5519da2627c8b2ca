# Rig family cmu_daz_friendly: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# CMU Daz-friendly release (cmu/daz): hip/abdomen/chest/neck/head; no toe joint, so the toe is the
# foot's End Site (the toe tip); the hand direction is the middle-finger base.
priority: 3          # ties between families that fit a skeleton equally well: lower first
Hips: hip
LeftUpLeg: lThigh
LeftLeg: lShin
LeftFoot: lFoot
LeftToeBase: lFoot/end
RightUpLeg: rThigh
RightLeg: rShin
RightFoot: rFoot
RightToeBase: rFoot/end
Spine: abdomen
Spine1: chest
Neck1: neck
Head: head
LeftArm: lShldr
LeftForeArm: lForeArm
LeftHand: lHand
LeftHandIndex1: lMid1
RightArm: rShldr
RightForeArm: rForeArm
RightHand: rHand
RightHandIndex1: rMid1
