# dm_control's humanoid (suite/humanoid.xml, dm_control 1.0.53, Apache-2.0; see
# README.md here): drafted by `anima character init humanoid.xml`, then reviewed:
# kept as drafted, including right_hip_y's range mirrored from left_hip_y's
# (the MJCF has [-110, 20] on the right, [-120, 20] on the left), so that the
# legs' symmetry is exact.
name: humanoid
mjcf: humanoid.xml
root: torso
# actuated joints: a body's hinges, one strength each. Mirror signs (+1/-1) come
# from the hinge axes under the sagittal mirror; kp = 2, kv = 0.1 per N*m of limit.
joints:
  - body: lower_waist
    dofs: {abdomen_z: -1, abdomen_y: +1}
    torque_limit: 40  # N*m, from the model's actuators (gear x control range)
    kp: 80
    kv: 4
  - body: pelvis
    dofs: {abdomen_x: -1}
    torque_limit: 40  # N*m, from the model's actuators (gear x control range)
    kp: 80
    kv: 4
  - body: right_thigh
    dofs: {right_hip_x: +1, right_hip_z: +1, right_hip_y: +1}
    torque_limit: 120  # N*m, from the model's actuators (gear x control range)
    kp: 240
    kv: 12
    ranges:
      right_hip_y: [-120, 20]  # the MJCF has [-110, 20]; mirrored from left_hip_y
  - body: right_shin
    dofs: {right_knee: +1}
    torque_limit: 80  # N*m, from the model's actuators (gear x control range)
    kp: 160
    kv: 8
  - body: right_foot
    dofs: {right_ankle_y: +1, right_ankle_x: -1}
    torque_limit: 20  # N*m, from the model's actuators (gear x control range)
    kp: 40
    kv: 2
  - body: left_thigh
    dofs: {left_hip_x: +1, left_hip_z: +1, left_hip_y: +1}
    torque_limit: 120  # N*m, from the model's actuators (gear x control range)
    kp: 240
    kv: 12
  - body: left_shin
    dofs: {left_knee: +1}
    torque_limit: 80  # N*m, from the model's actuators (gear x control range)
    kp: 160
    kv: 8
  - body: left_foot
    dofs: {left_ankle_y: +1, left_ankle_x: -1}
    torque_limit: 20  # N*m, from the model's actuators (gear x control range)
    kp: 40
    kv: 2
  - body: right_upper_arm
    dofs: {right_shoulder1: -1, right_shoulder2: -1}
    torque_limit: 20  # N*m, from the model's actuators (gear x control range)
    kp: 40
    kv: 2
  - body: right_lower_arm
    dofs: {right_elbow: +1}
    torque_limit: 40  # N*m, from the model's actuators (gear x control range)
    kp: 80
    kv: 4
  - body: left_upper_arm
    dofs: {left_shoulder1: -1, left_shoulder2: -1}
    torque_limit: 20  # N*m, from the model's actuators (gear x control range)
    kp: 40
    kv: 2
  - body: left_lower_arm
    dofs: {left_elbow: +1}
    torque_limit: 40  # N*m, from the model's actuators (gear x control range)
    kp: 80
    kv: 4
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
