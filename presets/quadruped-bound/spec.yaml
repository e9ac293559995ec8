character: quadruped
rewards:
- {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 1.5, priority: 0.4}
- {label: TorsoUpright, objective: maximize, tol_min: 0.0, tol_max: 1.0, priority: 0.1}
symmetry: {hip_front: S, knee_front: S, ankle_front: S, hip_back: S, knee_back: S, ankle_back: S}
termination: {head_below: null}
training: {preset: fast, steps: 1500000}
