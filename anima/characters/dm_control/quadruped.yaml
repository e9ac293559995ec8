# dm_control's quadruped (suite/quadruped.xml, dm_control 1.0.53, Apache-2.0; see
# README.md here): drafted by `anima character init quadruped.xml`, then reviewed:
# the chest role added (the torso). Its tendon-driven actuators are replaced by
# a PD actuator per hinge; the ball and the arena are left out.
name: quadruped
mjcf: quadruped.xml
root: torso
# actuated joints: a body's hinges, one strength each. Mirror signs (+1/-1) come
# from the hinge axes under the sagittal mirror; kp = 2, kv = 0.1 per N*m of limit.
joints:
  - body: hip_front_left
    dofs: {yaw_front_left: -1, pitch_front_left: +1}
    torque_limit: 370.1  # N*m, from the masses: the body's weight shared by the feet x 0.70 m lever
    kp: 740.2
    kv: 37.01
  - body: knee_front_left
    dofs: {knee_front_left: +1}
    torque_limit: 317.4  # N*m, from the masses: the body's weight shared by the feet x 0.60 m lever
    kp: 634.8
    kv: 31.74
  - body: ankle_front_left
    dofs: {ankle_front_left: +1}
    torque_limit: 157.6  # N*m, from the masses: the body's weight shared by the feet x 0.30 m lever
    kp: 315.2
    kv: 15.76
  - body: hip_front_right
    dofs: {yaw_front_right: -1, pitch_front_right: +1}
    torque_limit: 370.1  # N*m, from the masses: the body's weight shared by the feet x 0.70 m lever
    kp: 740.2
    kv: 37.01
  - body: knee_front_right
    dofs: {knee_front_right: +1}
    torque_limit: 317.4  # N*m, from the masses: the body's weight shared by the feet x 0.60 m lever
    kp: 634.8
    kv: 31.74
  - body: ankle_front_right
    dofs: {ankle_front_right: +1}
    torque_limit: 157.6  # N*m, from the masses: the body's weight shared by the feet x 0.30 m lever
    kp: 315.2
    kv: 15.76
  - body: hip_back_right
    dofs: {yaw_back_right: -1, pitch_back_right: +1}
    torque_limit: 370.1  # N*m, from the masses: the body's weight shared by the feet x 0.70 m lever
    kp: 740.2
    kv: 37.01
  - body: knee_back_right
    dofs: {knee_back_right: +1}
    torque_limit: 317.4  # N*m, from the masses: the body's weight shared by the feet x 0.60 m lever
    kp: 634.8
    kv: 31.74
  - body: ankle_back_right
    dofs: {ankle_back_right: +1}
    torque_limit: 157.6  # N*m, from the masses: the body's weight shared by the feet x 0.30 m lever
    kp: 315.2
    kv: 15.76
  - body: hip_back_left
    dofs: {yaw_back_left: -1, pitch_back_left: +1}
    torque_limit: 370.1  # N*m, from the masses: the body's weight shared by the feet x 0.70 m lever
    kp: 740.2
    kv: 37.01
  - body: knee_back_left
    dofs: {knee_back_left: +1}
    torque_limit: 317.4  # N*m, from the masses: the body's weight shared by the feet x 0.60 m lever
    kp: 634.8
    kv: 31.74
  - body: ankle_back_left
    dofs: {ankle_back_left: +1}
    torque_limit: 157.6  # N*m, from the masses: the body's weight shared by the feet x 0.30 m lever
    kp: 315.2
    kv: 15.76
# limb pairs (left, right), found from the names and confirmed by the
# mirrored body positions
pairs:
  hip_front: [hip_front_left, hip_front_right]
  knee_front: [knee_front_left, knee_front_right]
  ankle_front: [ankle_front_left, ankle_front_right]
  hip_back: [hip_back_left, hip_back_right]
  knee_back: [knee_back_left, knee_back_right]
  ankle_back: [ankle_back_left, ankle_back_right]
# roles the info labels read; a missing role makes its labels unavailable
roles:
  pelvis: torso
  chest: torso  # reviewed: one trunk body, so TorsoUpright reads it
# bodies allowed to touch the ground (any other contact ends an episode)
ground_contacts: [toe_front_left, toe_front_right, toe_back_right, toe_back_left]
poses:
  stand: {}  # every hinge at 0: the MJCF's reference pose
