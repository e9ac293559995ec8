# dm_control's humanoid (suite/humanoid.xml, dm_control 1.0.53, Apache-2.0; see
# README.md here): drafted by `anima character init humanoid.xml`, then reviewed:
# - torque limits 2 x the drafted ones (its motors' gear x control range, sized
#   for dm_control's torque-controlled tasks) and kp = 10 x limit (the draft's 2 x):
#   with the drafted gains the hold-pose action let it fall within 2 s; with these
#   it stands on PD alone (4 simulations, 4 s), as the Walker does; kv = 0.1 x limit;
# - right_hip_y's range mirrored from left_hip_y's, as drafted (the MJCF has
#   [-110, 20] on the right, [-120, 20] on the left), so the legs' symmetry is exact.
name: humanoid
mjcf: humanoid.xml
root: torso
# actuated joints: a body's hinges, one strength each. Mirror signs (+1/-1) come
# from the hinge axes under the sagittal mirror; kp = 2, kv = 0.1 per N*m of limit.
joints:
  - body: lower_waist
    dofs: {abdomen_z: -1, abdomen_y: +1}
    torque_limit: 80  # N*m, 2 x the model's motor (gear x control range)
    kp: 800
    kv: 8
  - body: pelvis
    dofs: {abdomen_x: -1}
    torque_limit: 80  # N*m, 2 x the model's motor (gear x control range)
    kp: 800
    kv: 8
  - body: right_thigh
    dofs: {right_hip_x: +1, right_hip_z: +1, right_hip_y: +1}
    torque_limit: 240  # N*m, 2 x the model's motor (gear x control range)
    kp: 2400
    kv: 24
    ranges:
      right_hip_y: [-120, 20]  # the MJCF has [-110, 20]; mirrored from left_hip_y
  - body: right_shin
    dofs: {right_knee: +1}
    torque_limit: 160  # N*m, 2 x the model's motor (gear x control range)
    kp: 1600
    kv: 16
  - body: right_foot
    dofs: {right_ankle_y: +1, right_ankle_x: -1}
    torque_limit: 40  # N*m, 2 x the model's motor (gear x control range)
    kp: 400
    kv: 4
  - body: left_thigh
    dofs: {left_hip_x: +1, left_hip_z: +1, left_hip_y: +1}
    torque_limit: 240  # N*m, 2 x the model's motor (gear x control range)
    kp: 2400
    kv: 24
  - body: left_shin
    dofs: {left_knee: +1}
    torque_limit: 160  # N*m, 2 x the model's motor (gear x control range)
    kp: 1600
    kv: 16
  - body: left_foot
    dofs: {left_ankle_y: +1, left_ankle_x: -1}
    torque_limit: 40  # N*m, 2 x the model's motor (gear x control range)
    kp: 400
    kv: 4
  - body: right_upper_arm
    dofs: {right_shoulder1: -1, right_shoulder2: -1}
    torque_limit: 40  # N*m, 2 x the model's motor (gear x control range)
    kp: 400
    kv: 4
  - body: right_lower_arm
    dofs: {right_elbow: +1}
    torque_limit: 80  # N*m, 2 x the model's motor (gear x control range)
    kp: 800
    kv: 8
  - body: left_upper_arm
    dofs: {left_shoulder1: -1, left_shoulder2: -1}
    torque_limit: 40  # N*m, 2 x the model's motor (gear x control range)
    kp: 400
    kv: 4
  - body: left_lower_arm
    dofs: {left_elbow: +1}
    torque_limit: 80  # N*m, 2 x the model's motor (gear x control range)
    kp: 800
    kv: 8
# limb pairs (left, right), found from the names and confirmed by the
# mirrored body positions
pairs:
  thigh: [left_thigh, right_thigh]
  shin: [left_shin, right_shin]
  foot: [left_foot, right_foot]
  upper_arm: [left_upper_arm, right_upper_arm]
  lower_arm: [left_lower_arm, right_lower_arm]
# roles the info labels read; a missing role makes its labels unavailable
roles:
  pelvis: pelvis
  chest: torso
  head: head
  left_hand: left_hand
  left_foot: left_foot
  right_hand: right_hand
  right_foot: right_foot
  left_upper_arm: left_upper_arm
  left_forearm: left_lower_arm
  right_upper_arm: right_upper_arm
  right_forearm: right_lower_arm
# bodies allowed to touch the ground (any other contact ends an episode)
ground_contacts: [left_foot, right_foot]
poses:
  stand: {}  # every hinge at 0: the MJCF's reference pose
