# Case 1 (section 4): no measurement noise; true mu = 0.5, sigma = 2.0 N s/m.
# Every parameter not named here takes the default of frictionga_ros/params.py (Tables I-III).
/**:
  ros__parameters:
    case: case1
    friction_model: coulomb_viscous
    mu: 0.5
    sigma: 2.0
    compensation: learner
    learner: ga
