# squat — the seed's §5.2.4, Figures 36-38: pelvis height follows a slider.
# Seed: PelvisHeight [1.0, 2.5] units -> 0.4..1.0 m (0.4 m per unit: our pelvis
# stands at 1.0 m); minimize AngVelSumMag 0..50 p 0.1 (rad/s, unscaled);
# minimize CoMHorDistToFeet p 0.2; all pairs symmetric; the seed's final locks: head
# rotation and the feet's translation (its first test also locked the chest and the
# hands). The seed gives no CoMHorDistToFeet tolerance and keeps the auto error
# term's defaults (0.2..2 units p 0.3). Ours are tuned so that the deepest heights
# can be reached (docs/results.md, squat; benchmarks/squat_reach.py): the error term
# 0.04..0.4 m (satisfied inside the 8 cm bar, steep near it), CoMHorDistToFeet
# satisfied up to 0.25 m and graded to 0.6 m: with the chest free, a pelvis at
# 0.40 m needs the centre of mass 0.28 m off the feet. With 0.05..0.3 m the policy
# kept the CoM over the feet and stopped at 0.55 m (benchmarks/variants/squat-first.yaml).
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
