# Baseline of Fig. 5: case 1's friction and no compensation (u = 0 throughout).
/**:
  ros__parameters:
    case: no_compensation
    friction_model: coulomb_viscous
    mu: 0.5
    sigma: 2.0
    compensation: none
