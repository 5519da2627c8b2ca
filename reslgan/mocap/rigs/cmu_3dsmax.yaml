# Rig family cmu_3dsmax: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# CMU 3ds Max release (names from the ASF: lhumerus -> LeftShoulder, lfemur -> LeftHip); no files in
# ../shared/mocap, verified by tests/test_rigs.py. LeftHip = thigh, LeftShoulder = upper arm,
# Chest/Chest2 = upperback/thorax, Neck = upper neck, LFingers = hand index; CMU units.
priority: 7          # ties between families that fit a skeleton equally well: lower first
Hips: Hips
LeftUpLeg: LeftHip
LeftLeg: LeftKnee
LeftFoot: LeftAnkle
LeftToeBase: LeftToe
RightUpLeg: RightHip
RightLeg: RightKnee
RightFoot: RightAnkle
RightToeBase: RightToe
Spine: Chest
Spine1: Chest2
Neck1: Neck
Head: Head
LeftArm: LeftShoulder
LeftForeArm: LeftElbow
LeftHand: LeftWrist
LeftHandIndex1: LFingers
RightArm: RightShoulder
RightForeArm: RightElbow
RightHand: RightWrist
RightHandIndex1: RFingers
