# The recommended compensation (not one of the paper's cases): case 1's plant, the friction
# learned by recursive least squares on the residual of eq 14 with a disturbance observer on
# what eq 12 lacks (learner rls_dob, Q filter 50 Hz), applied on the desired velocity
# (compensation_law desired). 20 s: the 10 s learning period of eq 20, then 10 s holding.
# Measured (frictionga compare --law ..., docs/compensation.md): hold-phase position rms
# 0.046 mm, as the same plant without friction; the largest error while learning 0.47 mm.
# For another plant or case keep these four lines and change the plant's (e.g. -p
# friction_model:=stribeck, -p engine:=mujoco).
/**:
  ros__parameters:
    case: recommended
    friction_model: coulomb_viscous
    mu: 0.5
    sigma: 2.0
    compensation: learner
    learner: rls_dob
    compensation_law: desired
    observer_cutoff: 50.0
    duration: 20.0
