# hands — the seed's §5.3.1, Figures 39-42: both hands reach spheres steered in 3D.
# Every body but the arms is locked (rotation and translation), so only the
# shoulders and elbows learn. The seed's boxes (Unity axes, Walker units: x
# [-0.5, 1.7], height [2.0, 5.0], lateral [-0.5, 2.0] for the left hand) scale by
# 0.4 m per unit to x [-0.2, 0.68], z [0.8, 2.0], y [-0.2, 0.8] m, much of it beyond
# the arm's reach (shoulder at (0, +-0.2, 1.44) m, wrist 0.56 m away), where no
# policy can come within the 10 cm bar. We draw the targets in a box in front of
# each shoulder that the wrist can reach (its far corners about 1 cm beyond):
# world frame (x forward, y left, z up), left hand on the left, right on the right.
# Auto error terms: the seed's defaults 0.2..2 units p 0.3 scale to 0.08..0.8 m; we
# tighten tol_min to 0.04 m so that "satisfied" lies inside the 10 cm bar.
# Minimize each hand's speed 0..10 p 0.3 (seed) -> 0..4.0 m/s, p 0.2 here so
# that the priorities (two auto error terms at 0.3) sum to 1.
character: walker
scene: {type: flat}
initial_pose: stand
realtime_positions:
  - label: LeftHand
    min: [0.05, 0.12, 1.14]
    max: [0.40, 0.48, 1.74]
    generation: random_at_episode_start
    error_reward: {tol_min: 0.04, tol_max: 0.8, priority: 0.3}
  - label: RightHand
    min: [0.05, -0.48, 1.14]
    max: [0.40, -0.12, 1.74]
    generation: random_at_episode_start
    error_reward: {tol_min: 0.04, tol_max: 0.8, priority: 0.3}
rewards:
  - {label: LeftHandSpeed, objective: minimize, tol_min: 0.0, tol_max: 4.0, priority: 0.2}
  - {label: RightHandSpeed, objective: minimize, tol_min: 0.0, tol_max: 4.0, priority: 0.2}
locks:
  pelvis: [rotation, translation]
  spine: [rotation, translation]
  chest: [rotation, translation]
  head: [rotation, translation]
  left_thigh: [rotation, translation]
  left_shin: [rotation, translation]
  left_foot: [rotation, translation]
  right_thigh: [rotation, translation]
  right_shin: [rotation, translation]
  right_foot: [rotation, translation]
# Short episodes: each draws new targets, so 3 s episodes show the arms five times
# as many reaches per step of training as 10 s ones; the horizon is short too (a
# reach takes well under a second: gamma 0.95, as the reaching test of the training issue).
termination: {head_below: null, ground_contact: false, max_seconds: 3.0}
# kl_target 0: the fixed step size, as this preset was trained (see docs/training.md).
training: {preset: fast, gamma: 0.95, kl_target: 0.0}
