# The recommended compensation (not one of the paper's cases): case 1's plant, the friction
# learned by recursive least squares on the residual of eq 14 with a disturbance observer on
# what eq 12 lacks (learner rls_dob, Q filter 50 Hz), applied on the desired velocity
# (compensation_law desired); the residual built from the torque the plant reports it held
# (learner_torque measured), its regression on the reference's instruments (regression_
# instruments reference: unbiased under sensor noise, docs/learners.md) and the controller's
# Smith predictor (predictor smith) over the loop delay, so that it holds under delay too
# (docs/compensation.md, Loop delay). 20 s: the 10 s
# learning period of eq 20, then 10 s holding. For another plant or case keep these lines
# and change the plant's (e.g. -p friction_model:=stribeck, -p engine:=mujoco); for a real
# loop delay set assumed_delay to it (free running: the delay `frictionga replay` or the
# report measured, docs/results.md).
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
    learner_torque: measured
    regression_instruments: reference
    predictor: smith
    duration: 20.0
