# squat-deep — squat-first.yaml (the first squat preset) with two tolerances
# retuned, for its deepest commanded heights (docs/results.md, squat). With its locks (the chest held
# at its crouch pitch, the ankles pinned where the crouch put them) and the joint
# ranges, a pelvis at 0.52 m needs the centre of mass 0.11 m off the feet, at 0.44 m
# about 0.47 m off (benchmarks/squat_reach.py). The preset's CoMHorDistToFeet (tol
# 0.05..0.3 m) pays nothing there, while its height error term (tol 0.04..0.8 m)
# still pays 73% at 0.15 m off: sitting at 0.55 m scores more than going down. Here
# the CoM term grades out to 0.6 m and the error term to 0.4 m, priorities unchanged
# (the seed's method: tune tolerances, not weights).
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
  - {label: CoMHorDistToFeet, objective: minimize, tol_min: 0.05, tol_max: 0.6, priority: 0.2}
symmetry: {thighs: S, shins: S, feet: S, arms: S, forearms: S}
locks:
  head: [rotation]
  chest: [rotation]
  left_foot: [translation]
  right_foot: [translation]
termination: {head_below: 0.3}
training: {preset: fast}
