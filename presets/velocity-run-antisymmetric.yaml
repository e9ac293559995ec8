# velocity-run-antisymmetric — the seed's §5.2.3, Figures 34-35: the velocity run
# (§5.2.2, see velocity-run.yaml for the scaling of the seed's values) with every
# limb pair antisymmetric, for coordinated arms while the speed follows the slider.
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
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
