# Case 2: measurement noise, zero mean, uniform, up to 0.1 %, 0.5 %, 0.1 % on x1, x1dot, f_n.
/**:
  ros__parameters:
    case: case2
    friction_model: coulomb_viscous
    mu: 0.5
    sigma: 2.0
    noise_x1: 0.001
    noise_x1dot: 0.005
    noise_f_n: 0.001
    noise_relative: true
    compensation: learner
    learner: ga
