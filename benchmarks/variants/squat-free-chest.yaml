# squat-free-chest — the seed's final squat (§5.2.4: "a new test without the
# artificial constraints of the hands and the chest", with CoMHorDistToFeet added):
# squat-first.yaml (the first squat preset) without the chest's rotation lock, and with squat-deep's
# tolerances (CoMHorDistToFeet graded to 0.6 m, the height error to 0.4 m).
# benchmarks/squat_reach.py: with the chest locked at its crouch pitch, a pelvis at
# 0.44 m needs the centre of mass about 0.47 m off the feet; with the chest free,
# about 0.23 m.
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
  left_foot: [translation]
  right_foot: [translation]
termination: {head_below: 0.3}
training: {preset: fast}
