# Rig family biovision_19j: a joint map (canonical joint -> source joint, or '<joint>/end' for its End Site),
# the format of docs/joint_map_example.yaml; reslgan.mocap.retarget detects the family from these names.
# BioVision / MotionBuilder 19 joints, no toes or fingers (no files in ../shared/mocap, verified by
# tests/test_rigs.py): toe = the LeftAnkle End Site, hand index = the LeftWrist End Site.
priority: 8          # ties between families that fit a skeleton equally well: lower first
Hips: Hips
LeftUpLeg: LeftHip
LeftLeg: LeftKnee
LeftFoot: LeftAnkle
LeftToeBase: LeftAnkle/end
RightUpLeg: RightHip
RightLeg: RightKnee
RightFoot: RightAnkle
RightToeBase: RightAnkle/end
Spine: Chest
Spine1: Chest2
Neck1: Neck
Head: Head
LeftArm: LeftShoulder
LeftForeArm: LeftElbow
LeftHand: LeftWrist
LeftHandIndex1: LeftWrist/end
RightArm: RightShoulder
RightForeArm: RightElbow
RightHand: RightWrist
RightHandIndex1: RightWrist/end
