# Every section of the format, with values away from their defaults.
character: walker
plugins: [my_labels.py]
scene:
  type: stairs
  step_height: 0.12
  steps: 6
physics:
  sim_dt: 0.004
  ctrl_dt: 0.02
  backend: cpu
  reset_noise_deg: 1.5
poses: poses.yaml
initial_pose: lunge
realtime_info:
  - label: CoMVelX
    min: 0.0
    max: 3.0
    generation: sweep
    period_s: 8.0
    error_reward: {tol_min: 0.1, tol_max: 5.0, priority: 0.2}
realtime_positions:
  - label: LeftHand
    min: [-0.5, 0.2, 0.5]
    max: [0.5, 0.6, 1.5]
    horizontal_only: true
rewards:
  - label: HeadHeightRelFeet
    objective: maximize
    tol_min: 0.0
    tol_max: 1.5
    priority: 0.1
  - label: LeftHandX
    objective: minimize
    tol_min: 0.0
    tol_max: 2.0
    priority: 0.1
  - label: HeadHeightRelFeet
    objective: maximize
    tol_min: 1.0
    tol_max: 1.6
    priority: 0.05
symmetry: {thighs: A, shins: a, feet: none, arms: S}
locks:
  head: [rotation]
  left_foot: [T, R]
termination:
  head_below: 0.5
  ground_contact: true
  allowed_contacts: [left_foot, right_foot, left_hand]
  max_seconds: 12.0
training:
  preset: walker
  steps: 2e6
  envs: 256
  seed: 3
  hidden: [256, 256]
  learning_rate: 3e-4
  entropy_coef: 0.0
  clip_epsilon: 0.2
  gae_lambda: 0.95
  gamma: 0.99
  batch_size: 1024
  buffer_size: 8192
  epochs: 4
  unroll: 16
  normalize: true
