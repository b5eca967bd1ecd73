# A robot's sensors (core/sensors.py), with the recommended compensation on case 1's plant:
# joint encoders of 2^18 counts per revolution (18-bit: the middle of the 2^16 to 2^20 of
# robot joint encoders), the joint velocity differenced from the counts and filtered at
# 50 Hz (about 24 um of end-effector position a count, 12 mm/s a count at 2 ms before the
# filter), and a force/torque sensor with 0.1 N of absolute uniform noise, a bias of 0.1 N
# and a drift of 0.002 N/s (0.12 N a minute: the 0.05 to 0.2 N of noise and the temperature
# drift of a six-axis sensor; shared/notes/delay-and-noise.md has the sources' figures).
# 20 s: the 10 s learning period of eq 20, then 10 s holding.
/**:
  ros__parameters:
    case: sensors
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
    encoder_counts: 262144
    encoder_velocity_cutoff: 50.0
    noise_f_n: 0.1
    noise_relative: false
    f_n_bias: 0.1
    f_n_drift: 0.002
