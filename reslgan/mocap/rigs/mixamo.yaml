# Rig family mixamo: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# Mixamo (mixamorig:Hips ..., any 'prefix:'); no files in ../shared/mocap, verified by tests/test_rigs.py.
# Spine is Spine1 (the middle of Spine, Spine1, Spine2), Spine1 is Spine2, where the arms and the neck
# branch; Neck1 is Neck; centimetres. Rigs exported without fingers end the hand in an End Site: the
# hand index is LeftHandMiddle1, else the LeftHand End Site (a list: the first found wins).
priority: 6          # ties between families that fit a skeleton equally well: lower first
Hips: Hips
LeftUpLeg: LeftUpLeg
LeftLeg: LeftLeg
LeftFoot: LeftFoot
LeftToeBase: LeftToeBase
RightUpLeg: RightUpLeg
RightLeg: RightLeg
RightFoot: RightFoot
RightToeBase: RightToeBase
Spine: Spine1
Spine1: Spine2
Neck1: Neck
Head: Head
LeftArm: LeftArm
LeftForeArm: LeftForeArm
LeftHand: LeftHand
LeftHandIndex1: [LeftHandMiddle1, LeftHand/end]
RightArm: RightArm
RightForeArm: RightForeArm
RightHand: RightHand
RightHandIndex1: [RightHandMiddle1, RightHand/end]
