# velocity-run-mirror — velocity-run (the seed's §5.2.2: forward speed follows a slider)
# with mirror symmetry, beyond the seed: every output free, but each minibatch trained on
# with its mirror image too (RSL-RL's augmentation), so the policy answers a mirrored
# state with the mirrored action. The free velocity run gallops with a lead foot
# (docs/results.md); this is the head-to-head against it, same spec otherwise.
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
mirror: true
training: {preset: fast}
