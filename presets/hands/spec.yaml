character: walker
realtime_positions:
- label: LeftHand
  min: [0.05, 0.12, 1.14]
  max: [0.4, 0.48, 1.74]
  generation: random_at_episode_start
  error_reward: {tol_min: 0.04, tol_max: 0.8, priority: 0.3}
- label: RightHand
  min: [0.05, -0.48, 1.14]
  max: [0.4, -0.12, 1.74]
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
termination: {head_below: null, ground_contact: false, max_seconds: 3.0}
training: {preset: fast, gamma: 0.95}
