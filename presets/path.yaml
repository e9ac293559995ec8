# path — the seed's §5.3.2, Figures 43-45: the pelvis follows a target moved on
# the ground (a click in the studio). Horizontal-only pelvis position, a new
# relative offset every 2 s (seed ±1 unit -> ±0.4 m at 0.4 m per unit; the target
# walks: after 10 s it has drifted about 0.5 m per axis),
# error term 0..3 p 0.1 (seed, scaled: 0..1.2 m at 0.4 m per unit; tol_min 0.1 so it can be met);
# The seed maximizes HeadHeightRelFeet 0..3.5 p 0.3 (scaled 0..1.4 m). Our standing
# Walker's head is 1.39 m above its feet, so that term is all but maxed out by standing
# still, and trained with it the character does not follow the target (0.54 m; standing
# still scores 0.51 m; docs/results.md, path). We use the seed's own fix from §5.2.1,
# the reference run's 0..5 p 0.1 (scaled 0..2.0 m). All pairs A.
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
