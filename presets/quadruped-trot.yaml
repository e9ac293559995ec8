# quadruped-trot: a gait by symmetry on dm_control's quadruped, as the Walker's
# biped/kangaroo/gallop (the seed's §5.4): run forward with every left/right leg pair
# antisymmetric (front and hind): each leg mirrors its twin half a stride apart, a
# trot (or a pace: symmetry does not couple front and hind). Rewards: the reference
# run's forward speed (tol_max scaled to the quadruped) and the torso upright.
character: quadruped
scene: {type: flat}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 1.5, priority: 0.4}
  - {label: TorsoUpright, objective: maximize, tol_min: 0.0, tol_max: 1.0, priority: 0.1}
training: {preset: fast, steps: 1500000}
symmetry: {hip_front: A, knee_front: A, ankle_front: A, hip_back: A, knee_back: A, ankle_back: A}
