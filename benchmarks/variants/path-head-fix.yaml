# path-head-fix — a variant of presets/path.yaml (docs/results.md, path): the head
# term as in the reference run's fix (tol 0..2.0 m, p 0.1) instead of the seed's
# 0..1.4 m p 0.3, which our standing Walker (head 1.39 m above its feet) all but
# maxes out by standing still.
# Original comment: path — the seed's §5.3.2, Figures 43-45: the pelvis follows a target moved on
# the ground (a click in the studio). Horizontal-only pelvis position, a new
# relative offset every 2 s (seed ±1 unit -> ±0.4 m at 0.4 m per unit; the target
# walks: after 10 s it has drifted about 0.5 m per axis),
# error term 0..3 p 0.1 (seed, scaled: 0..1.2 m at 0.4 m per unit; tol_min 0.1 so it can be met);
# maximize HeadHeightRelFeet 0..3.5 p 0.3 (scaled 0..1.4 m); all pairs A.
character: walker
scene: {type: flat}
initial_pose: stand
realtime_positions:
  - label: Pelvis
    min: [-0.4, -0.4, 0.0]
    max: [0.4, 0.4, 0.0]
    generation: random_during_episode
    interval_s: 2.0
    horizontal_only: true
    error_reward: {tol_min: 0.1, tol_max: 1.2, priority: 0.1}
rewards:
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
training: {preset: fast}
