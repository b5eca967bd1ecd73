# Case 3: the plant's friction has the Stribeck effect (eq 13, c1 = 1, c2 = 0.01, c3 = 1);
# the learner still fits the Coulomb + viscous model of eq 12.
/**:
  ros__parameters:
    case: case3
    friction_model: stribeck
    mu: 0.5
    sigma: 2.0
    stribeck_c1: 1.0
    stribeck_c2: 0.01
    stribeck_c3: 1.0
    compensation: learner
    learner: ga
