# reference-run-first — the seed's §5.2.1 first attempt, for claim (c) of
# docs/results.md: the reference run (presets/reference-run.yaml) with the head
# term as the seed first set it, HeadHeightRelFeet tol 0..3.5 units with priority
# 0.4 (-> 0..1.4 m at 0.4 m per unit: below our standing head's ~1.6 m, so it can
# be satisfied, and then it stops guiding). The seed then raised tol_max to 5 units
# (2.0 m) and lowered the priority to 0.1: that is presets/reference-run.yaml.
character: walker
scene: {type: flat}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 1.4, priority: 0.4}
training: {preset: fast}
