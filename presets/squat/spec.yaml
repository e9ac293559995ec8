character: walker
initial_pose: crouch
realtime_info:
- label: PelvisHeight
  min: 0.4
  max: 1.0
  generation: random_at_episode_start
  error_reward: {tol_min: 0.04, tol_max: 0.8, priority: 0.3}
rewards:
- {label: AngVelSumMag, objective: minimize, tol_min: 0.0, tol_max: 50.0, priority: 0.1}
- {label: CoMHorDistToFeet, objective: minimize, tol_min: 0.05, tol_max: 0.3, priority: 0.2}
symmetry: {thighs: S, shins: S, feet: S, arms: S, forearms: S}
locks:
  chest: [rotation]
  head: [rotation]
  left_foot: [translation]
  right_foot: [translation]
termination: {head_below: 0.3}
training: {preset: fast}
