# Case 4: 1 % error on H in the controller's copy of eqs 6-7 (not in the plant).
/**:
  ros__parameters:
    case: case4
    friction_model: coulomb_viscous
    mu: 0.5
    sigma: 2.0
    h_error: 0.01
    compensation: learner
    learner: ga
