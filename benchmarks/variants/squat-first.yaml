# squat-first — the squat preset as first written (docs/results.md, squat): the
# seed's first squat locks (head and chest rotation, feet translation) with its final
# CoMHorDistToFeet term, tol 0.05..0.3 m. It bottoms out at about 0.55 m (14/16
# heights within 8 cm). presets/squat.yaml is squat-loose-balance.
# squat — the seed's §5.2.4, Figures 36-38: pelvis height follows a slider.
# Seed: PelvisHeight [1.0, 2.5] units -> 0.4..1.0 m (0.4 m per unit: our pelvis
# stands at 1.0 m); minimize AngVelSumMag 0..50 p 0.1 (rad/s, unscaled);
# minimize CoMHorDistToFeet (seed tolerance not given: 0.05..0.3 m, p 0.2);
# all pairs symmetric; head and chest rotation and the feet's translation locked.
# The auto error term kept the seed's defaults, 0.2..2 units p 0.3 -> 0.08..0.8 m;
# we tighten tol_min to 0.04 m so that "satisfied" lies inside the 8 cm bar.
character: walker
scene: {type: flat}
initial_pose: crouch
realtime_info:
  - label: PelvisHeight
    min: 0.4
    max: 1.0
    generation: random_at_episode_start
    error_reward: {tol_min: 0.04, tol_max: 0.8, priority: 0.3}
rewards:
  - {label: AngVelSumMag, objective: minimize, tol_min: 0.0, tol_max: 50.0, priority: 0.1}
  - {label: CoMHorDistToFeet, objective: minimize, tol_min: 0.05, tol_max: 0.3, priority: 0.2}
symmetry: {thighs: S, shins: S, feet: S, arms: S, forearms: S}
locks:
  head: [rotation]
  chest: [rotation]
  left_foot: [translation]
  right_foot: [translation]
termination: {head_below: 0.3}
training: {preset: fast}
