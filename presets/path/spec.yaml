character: walker
realtime_positions:
- label: Pelvis
  min: [-0.4, -0.4, 0.0]
  max: [0.4, 0.4, 0.0]
  generation: random_during_episode
  horizontal_only: true
  interval_s: 2.0
  error_reward: {tol_min: 0.1, tol_max: 1.2, priority: 0.1}
rewards:
- {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
training: {preset: fast}
