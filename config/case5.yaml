# Case 5: 5 % sinusoidal variation of mu and sigma with x1 (wavelength a parameter, 0.1 m).
/**:
  ros__parameters:
    case: case5
    friction_model: position_dependent
    mu: 0.5
    sigma: 2.0
    position_variation: 0.05
    position_wavelength: 0.1
    compensation: learner
    learner: ga
