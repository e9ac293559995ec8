# hands — the seed's §5.3.1, Figures 41-42: both hands reach spheres steered in 3D.
# Every body but the arms is locked (rotation and translation), so only the
# shoulders and elbows learn. The seed's boxes (Unity axes, Walker units) are
# re-drawn as the same reach envelope of our 1.7 m character, in metres, world
# frame (x forward, y left, z up): left hand on the left, right on the right.
# Minimize each hand's speed 0..10 p 0.3 (seed) -> 0..4.0 m/s, p 0.2 here so
# that the priorities (two auto error terms at 0.3) sum to 1.
character: walker
scene: {type: flat}
initial_pose: stand
realtime_positions:
  - label: LeftHand
    min: [-0.2, 0.0, 0.7]
    max: [0.6, 0.7, 1.8]
    generation: random_at_episode_start
  - label: RightHand
    min: [-0.2, -0.7, 0.7]
    max: [0.6, 0.0, 1.8]
    generation: random_at_episode_start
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
termination: {head_below: null, ground_contact: false}
training: {preset: fast}
