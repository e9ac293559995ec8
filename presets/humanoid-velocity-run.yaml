# humanoid-velocity-run: the velocity run (velocity-run.yaml) on dm_control's
# humanoid (anima/characters/dm_control), a character Anima was not tuned for:
# 1.5 m, 41 kg, 21 DoFs, no neck, ball-less hips as three hinges. Forward speed
# follows a slider over 0..2 m/s; the head term is the Walker's with tol_max
# scaled to its height (head about 1.4 m above the feet standing). Every limb pair
# is antisymmetric, as velocity-run-antisymmetric.yaml: half the leg and arm actions
# to learn, which halved the Walker's training.
character: humanoid
scene: {type: flat}
initial_pose: stand
realtime_info:
  - label: CoMVelX
    min: 0.0
    max: 2.0
    generation: sweep
    period_s: 10.0
    error_reward: {tol_min: 0.04, tol_max: 2.0, priority: 0.4}
rewards:
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 1.6, priority: 0.1}
training: {preset: fast, steps: 6000000}
symmetry: {thigh: A, shin: A, foot: A, upper_arm: A, lower_arm: A}
