# The seed's Walker (ML-Agents' Walker), rebuilt in MJCF at human proportions:
# 1.70 m, 70 kg, 16 bodies, 13 actuated joints, 26 DoFs; hands are fixed to the
# forearms. Joint ranges are ML-Agents' (degrees); the seed's X axis (flexion) is
# our y, its Y (twist) our z, its Z (lateral bend) our x. Gains: kp = 2 x torque
# limit (ML-Agents' Walker ratio), kv = 0.1 x torque limit; the ankles kp = 5 x
# limit (two ankles must out-stiffen gravity's toppling torque, about
# m*g*h_com = 70*9.81*0.99 = 680 N*m/rad, to stand on PD alone).
# Mirror signs: +1 for flexions (about y), -1 for abduction, twist and bend.
name: walker
mjcf: walker.xml
root: pelvis
# observation order: trunk and head, legs, arms
bodies: [pelvis, spine, chest, head, left_thigh, left_shin, left_foot, right_thigh, right_shin, right_foot, left_upper_arm, left_forearm, left_hand, right_upper_arm, right_forearm, right_hand]
joints:
  - {body: spine, torque_limit: 250, kp: 500, kv: 25,
     dofs: {spine_flex: +1, spine_twist: -1, spine_bend: -1}}
  - {body: chest, torque_limit: 200, kp: 400, kv: 20,
     dofs: {chest_flex: +1, chest_twist: -1, chest_bend: -1}}
  - {body: head, torque_limit: 60, kp: 120, kv: 6,
     dofs: {head_flex: +1, head_twist: -1}}
  - {body: left_thigh, torque_limit: 300, kp: 600, kv: 30,
     dofs: {left_thigh_flex: +1, left_thigh_abduct: -1}}
  - {body: left_shin, torque_limit: 250, kp: 500, kv: 25,
     dofs: {left_shin_flex: +1}}
  - {body: left_foot, torque_limit: 120, kp: 600, kv: 12,
     dofs: {left_foot_flex: +1, left_foot_invert: -1, left_foot_twist: -1}}
  - {body: left_upper_arm, torque_limit: 100, kp: 200, kv: 10,
     dofs: {left_upper_arm_flex: +1, left_upper_arm_abduct: -1}}
  - {body: left_forearm, torque_limit: 80, kp: 160, kv: 8,
     dofs: {left_forearm_flex: +1}}
  - {body: right_thigh, torque_limit: 300, kp: 600, kv: 30,
     dofs: {right_thigh_flex: +1, right_thigh_abduct: -1}}
  - {body: right_shin, torque_limit: 250, kp: 500, kv: 25,
     dofs: {right_shin_flex: +1}}
  - {body: right_foot, torque_limit: 120, kp: 600, kv: 12,
     dofs: {right_foot_flex: +1, right_foot_invert: -1, right_foot_twist: -1}}
  - {body: right_upper_arm, torque_limit: 100, kp: 200, kv: 10,
     dofs: {right_upper_arm_flex: +1, right_upper_arm_abduct: -1}}
  - {body: right_forearm, torque_limit: 80, kp: 160, kv: 8,
     dofs: {right_forearm_flex: +1}}
pairs:
  thighs: [left_thigh, right_thigh]
  shins: [left_shin, right_shin]
  feet: [left_foot, right_foot]
  arms: [left_upper_arm, right_upper_arm]
  forearms: [left_forearm, right_forearm]
roles:
  pelvis: pelvis
  chest: chest
  head: head
  left_hand: left_hand
  right_hand: right_hand
  left_foot: left_foot
  right_foot: right_foot
  left_upper_arm: left_upper_arm
  left_forearm: left_forearm
  right_upper_arm: right_upper_arm
  right_forearm: right_forearm
ground_contacts: [left_foot, right_foot]
poses:
  stand: {}
  crouch:
    left_thigh_flex: -45
    right_thigh_flex: -45
    left_shin_flex: 80
    right_shin_flex: 80
    left_foot_flex: -20
    right_foot_flex: -20
    spine_flex: 15
    chest_flex: 10
  arms_forward:
    left_upper_arm_flex: 90
    right_upper_arm_flex: 90
  run_ready:
    left_thigh_flex: -25
    right_thigh_flex: 10
    left_shin_flex: 30
    right_shin_flex: 20
    left_upper_arm_flex: -20
    right_upper_arm_flex: 20
    left_forearm_flex: 70
    right_forearm_flex: 70
    spine_flex: 5
