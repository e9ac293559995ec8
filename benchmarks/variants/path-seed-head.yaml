# path-seed-head — a variant of presets/path.yaml (docs/results.md, path): the head
# term with the seed's §5.3.2 values, maximize HeadHeightRelFeet 0..3.5 units p 0.3
# (scaled 0..1.4 m), in place of the preset's 0..2.0 m p 0.1. Our standing Walker's
# head is 1.39 m above its feet, so this term is all but maxed out by standing still:
# trained 4M decisions, the character stands (0.54 m from the target; standing still
# scores 0.51 m).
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
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 1.4, priority: 0.3}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
training: {preset: fast}
