# squat-loose-balance — squat-free-chest with CoMHorDistToFeet satisfied up to 0.25 m
# (tol 0.25..0.6 m) in place of 0.05 m. benchmarks/squat_reach.py: with the chest
# free, a pelvis at 0.44 m needs the centre of mass 0.23 m off the feet, at 0.40 m
# 0.28 m. squat-deep and squat-free-chest kept the CoM within 0.05 m most of the time
# and bottomed out at 0.54-0.58 m; here the balance term stops competing before
# 0.25 m, so the feet's pins hold the rest (the seed added the term so that this
# artificial balance would not show: this variant trades that for depth).
character: walker
scene: {type: flat}
initial_pose: crouch
realtime_info:
  - label: PelvisHeight
    min: 0.4
    max: 1.0
    generation: random_at_episode_start
    error_reward: {tol_min: 0.04, tol_max: 0.4, priority: 0.3}
rewards:
  - {label: AngVelSumMag, objective: minimize, tol_min: 0.0, tol_max: 50.0, priority: 0.1}
  - {label: CoMHorDistToFeet, objective: minimize, tol_min: 0.25, tol_max: 0.6, priority: 0.2}
symmetry: {thighs: S, shins: S, feet: S, arms: S, forearms: S}
locks:
  head: [rotation]
  left_foot: [translation]
  right_foot: [translation]
termination: {head_below: 0.3}
training: {preset: fast}
