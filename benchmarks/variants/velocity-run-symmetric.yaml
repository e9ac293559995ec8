# velocity-run-symmetric — the free version of presets/kangaroo-balanced.yaml, for claim (b) of
# docs/results.md: the same velocity run (CoMVelX swept 0..3 m/s), head term,
# initial pose and the kangaroo preset's symmetry, without the spine, chest and head
# rotation locks. The seed's §5.5 compares each balanced gait with its free run;
# velocity-run-antisymmetric plays this part for biped-balanced.
character: walker
scene: {type: flat}
initial_pose: stand
realtime_info:
  - label: CoMVelX
    min: 0.0
    max: 3.0
    generation: sweep
    period_s: 10.0
    error_reward: {tol_min: 0.04, tol_max: 2.0, priority: 0.4}
rewards:
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
training: {preset: fast}
symmetry: {thighs: S, shins: S, feet: S, arms: S, forearms: S}
