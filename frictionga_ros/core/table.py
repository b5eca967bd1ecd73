"""The parameter table as data: one :class:`Spec` a row (name, default, description, range,
the nodes that take it). :mod:`.params` validates values against it and reads case files;
``frictionga params`` prints it. Defaults follow Tables I-III of the paper and docs/paper.md.
"""
from __future__ import annotations

import math

from .spec import Spec

FRICTION_MODELS = ("none", "coulomb_viscous", "stribeck", "position_dependent", "lugre")
COMPENSATIONS = ("learner", "none")
LEARNERS = ("ga", "ga_regression", "rls", "adaptive", "rls_extended", "dob", "rls_dob",
            "ga_delayed")
LAWS = ("measured", "desired", "blend", "smooth")  # core/compensation.py
PREDICTORS = ("none", "smith")  # core/controller.py
TORQUES = ("recomputed", "measured")  # what the learners take as the torque over a sample
SELECTIONS = ("tournament", "roulette")
INDEXINGS = ("paper", "held", "residual")
ENGINES = ("native", "mujoco")
MUJOCO_FRICTION = ("coulomb_viscous", "none")  # what the MuJoCo plant can apply

NODES = ("plant", "controller", "learner", "recorder", "player", "viewer")
MAX_SAMPLES = 10_000_000  # samples of one run (5.6 h at 2 ms; its trace about 1 GB)
# who takes a row (Spec.takes)
PLANT, CONTROLLER, LEARNER = ("plant",), ("controller",), ("learner",)
CONTROLLER_LEARNER = ("controller", "learner")
LOCK_STEP = ("plant", "controller", "learner")  # the nodes of the lock-step
RUN = LOCK_STEP + ("recorder",)  # every node of a run
SPECS: dict[str, Spec] = {s.name: s for s in [
    # the run
    Spec("case", "case1", "name of the case this parameter set describes", takes=RUN),
    Spec("seed", 0, "seed of every random generator of the run (GA, measurement noise)", 0, 2**31 - 1,
       takes=("plant", "learner", "recorder")),
    Spec("dt", 0.002, "sample time Delta t in s (Table II); stamps name samples in whole "
       "nanoseconds, so at least 1 us", 1e-6, 0.1, takes=RUN),
    Spec("duration", 0.0, "simulated run length in s; 0 = the learning period N*N_gen*dt (eq 20)",
       0.0, 3600.0, takes=RUN),
    # the manipulator, Table I, III (group robot)
    Spec("l1", 0.5, "length of link 1 in m (Table I)", 0.0, 10.0, lo_open=True, takes=LOCK_STEP),
    Spec("l2", 0.4, "length of link 2 in m (Table I)", 0.0, 10.0, lo_open=True, takes=LOCK_STEP),
    Spec("m1", 3.0, "point mass at the distal end of link 1 in kg (Table I)", 0.0, 1000.0,
       lo_open=True, takes=LOCK_STEP),
    Spec("m2", 2.0, "point mass at the distal end of link 2 in kg (Table I)", 0.0, 1000.0,
       lo_open=True, takes=LOCK_STEP),
    Spec("gravity", 9.81, "gravity in m/s^2 along -x2; 0 for a horizontal plane", 0.0, 100.0,
       takes=LOCK_STEP),
    Spec("surface_x2", 0.7, "position l of the rigid surface x2 = l in m (Table III)", 0.0, 20.0,
       lo_open=True, takes=LOCK_STEP),
    Spec("q2_initial", -math.pi / 3, "initial elbow angle q2 in rad (Table III); q1 follows from "
       "the contact", -math.pi, 0.0, lo_open=True, takes=PLANT),
    # the task, eqs 23-24
    Spec("x1d_amplitude", 0.346, "amplitude A of x1d = -A cos(omega t) in m (eq 23)", 0.0, 10.0,
       takes=CONTROLLER_LEARNER),
    Spec("x1d_omega", 0.5, "angular frequency omega of x1d in rad/s (eq 23)", 0.0, 100.0, takes=CONTROLLER_LEARNER),
    Spec("f_n_desired", 10.0, "desired normal force |f_n^d| in N pressed onto the surface (eq 24)",
       0.0, 1000.0, takes=CONTROLLER_LEARNER),
    # the true friction of the plant, section 3.1
    Spec("friction_model", "coulomb_viscous", "friction of the plant's surface (section 3.1; "
       "lugre: the dynamic LuGre model, with its own parameters lugre_*, load-independent)",
       choices=FRICTION_MODELS, takes=PLANT),
    Spec("mu", 0.5, "true Coulomb coefficient mu (eq 12), dimensionless", 0.0, 10.0, takes=PLANT),
    Spec("sigma", 2.0, "true viscous coefficient sigma (eq 12) in N s/m", 0.0, 100.0, takes=PLANT),
    Spec("stribeck_c1", 1.0, "Stribeck amplitude c1 in N (eq 13)", 0.0, 100.0, takes=PLANT),
    Spec("stribeck_c2", 0.01, "Stribeck velocity c2 in m/s (eq 13)", 0.0, 10.0, lo_open=True,
       takes=PLANT),
    Spec("stribeck_c3", 1.0, "Stribeck exponent c3 (eq 13)", 0.0, 10.0, lo_open=True, takes=PLANT),
    Spec("position_variation", 0.05, "relative amplitude of the sinusoidal variation of mu and sigma "
       "with x1 (case 5)", 0.0, 1.0, takes=PLANT),
    Spec("position_wavelength", 0.1, "wavelength in m along x1 of that variation (case 5)", 0.0, 100.0,
       lo_open=True, takes=PLANT),
    # LuGre (Canudas de Wit, Olsson, Astrom & Lischinsky 1995, IEEE TAC 40(3) 419-425): the
    # bristle state z, dz/dt = v - sigma0 |v| z / g(v), g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2),
    # f = sigma0 z + sigma1 dz/dt + sigma2 v. sigma0, sigma1, vs and Fs/Fc = 1.5 are that
    # paper's values; Fc = 5 N and sigma2 = 2 N s/m are case 1's mu |f_n^d| and sigma
    Spec("lugre_sigma0", 1e5, "LuGre: bristle stiffness sigma0 in N/m (Canudas de Wit et al. 1995)",
       0.0, 1e9, lo_open=True, takes=PLANT),
    Spec("lugre_sigma1", 316.2, "LuGre: bristle damping sigma1 in N s/m (sqrt(sigma0), ibid.)",
       0.0, 1e6, takes=PLANT),
    Spec("lugre_sigma2", 2.0, "LuGre: viscous coefficient sigma2 in N s/m (case 1's sigma)", 0.0,
       1000.0, takes=PLANT),
    Spec("lugre_fc", 5.0, "LuGre: Coulomb level Fc in N (case 1's mu |f_n^d| = 0.5 x 10 N)", 0.0,
       1e4, lo_open=True, takes=PLANT),
    Spec("lugre_fs", 7.5, "LuGre: static (stiction) level Fs in N (1.5 Fc, ibid.)", 0.0, 1e4,
       lo_open=True, takes=PLANT),
    Spec("lugre_vs", 0.001, "LuGre: Stribeck velocity vs in m/s (ibid.)", 0.0, 10.0, lo_open=True,
       takes=PLANT),
    Spec("f_max_ratio", 1.0, "static friction limit f_max = f_max_ratio * mu * |f_n| (eq 10)", 0.0,
       10.0, takes=PLANT),
    Spec("stick_velocity", 1e-4, "half width in m/s of the Karnopp stick band around v = 0", 0.0, 1.0,
       lo_open=True, takes=PLANT),
    # the plant's integrator and sensors
    Spec("engine", "native", "the plant's simulator: native (the constrained dynamics, RK4) or "
       "mujoco (MuJoCo's arm pressing on a plane through its contact model: "
       "core/mujoco_plant.py)", choices=ENGINES, takes=PLANT),
    Spec("substeps", 4, "engine native: RK4 steps per sample in the plant; the torque is held "
       "over the sample", 1, 1000, takes=PLANT),
    Spec("mujoco_cone", "elliptic", "engine mujoco: the friction cone (elliptic: Coulomb's; "
       "pyramidal: its facets)", choices=("elliptic", "pyramidal"), takes=PLANT),
    Spec("mujoco_impratio", 10.0, "engine mujoco: impratio, the friction constraint's stiffness "
       "relative to the normal one (higher: less creep while sticking)", 1.0, 1000.0,
       takes=PLANT),
    Spec("mujoco_timeconst", 0.02, "engine mujoco: the contact's solref time constant in s "
       "(critically damped; MuJoCo's default; at least 2 MuJoCo steps)", 0.0, 1.0,
       lo_open=True, takes=PLANT),
    Spec("mujoco_timeconst_friction", 1.0, "engine mujoco: solreffriction's time constant in s, "
       "the friction dimensions' own (elliptic cone): stiffer friction references make the "
       "sliding contact hop (docs/mujoco.md)", 0.0, 10.0, lo_open=True, takes=PLANT),
    Spec("mujoco_substeps", 1, "engine mujoco: MuJoCo steps of dt / mujoco_substeps per sample, "
       "the torque held (1: one 2 ms step, the contact measured as with 4: docs/mujoco.md)",
       1, 1000, takes=PLANT),
    Spec("noise_x1", 0.0, "measurement noise amplitude on x1 (uniform, zero mean; case 2: 0.001)",
       0.0, 1.0, takes=PLANT),
    Spec("noise_x1dot", 0.0, "measurement noise amplitude on x1dot (case 2: 0.005)", 0.0, 1.0,
       takes=PLANT),
    Spec("noise_f_n", 0.0, "measurement noise amplitude on f_n (case 2: 0.001)", 0.0, 1.0, takes=PLANT),
    Spec("noise_relative", True, "noise amplitudes are relative to the measured value (else in m, "
       "m/s, N)", takes=PLANT),
    # the loop delay (core/delay.py): when the plant applies each command
    Spec("loop_delay", 0.0, "loop delay tau in s: the torque computed from the measurement at "
       "t_k acts on the plant from t_k + tau on (the plant's step split at the arrival); 0: "
       "the paper's loop, the command acting over its own sample", 0.0, 1.0,
       takes=RUN),
    Spec("loop_delay_jitter", 0.0, "each command's delay is loop_delay plus this (s) times a "
       "uniform draw on [0, 1) (seeded: generator [seed, 3])", 0.0, 1.0, takes=RUN),
    Spec("loop_delay_trace", "", "plant: a file of one delay per command in s, one a line (nan: "
       "never arrives), instead of loop_delay and its jitter (a free-running run's, replayed: "
       "frictionga replay); empty: none", takes=("plant", "recorder")),
    # a robot's sensors beside case 2's noise (core/sensors.py), each off by default
    Spec("encoder_counts", 0, "plant: joint encoders of this many counts per revolution: the "
       "measured joint angles rounded to a count, the joint velocities their difference over "
       "the sample (filtered: encoder_velocity_cutoff), instead of case 2's x1 and x1dot "
       "noise; 0: none", 0, 2**31 - 1, takes=PLANT),
    Spec("encoder_velocity_cutoff", 0.0, "plant: bandwidth in Hz of the first-order low-pass on "
       "the encoders' differenced velocity; 0: the raw difference", 0.0, 250.0, takes=PLANT),
    Spec("f_n_bias", 0.0, "plant: bias of the force sensor, N, added to the measured normal "
       "force", -100.0, 100.0, takes=PLANT),
    Spec("f_n_drift", 0.0, "plant: slow drift of the force sensor's bias, N/s (f_n_bias + "
       "f_n_drift t)", -10.0, 10.0, takes=PLANT),
    Spec("max_normal_force", 200.0, "the plant stops the run when |f_n| exceeds this, in N", 0.0,
       1e6, lo_open=True, takes=PLANT),
    Spec("max_torque", 1000.0, "the plant's own joint torque limit in N m: a command beyond it "
       "stops the run (safety stop), whatever the controller's torque_limit", 0.0, 1e6,
       lo_open=True, takes=PLANT),
    Spec("max_speed", 10.0, "the plant stops the run when the end effector slides faster than this, "
       "in m/s, or leaves the arm's reach", 0.0, 1e3, lo_open=True, takes=PLANT),
    # the inner loop, eqs 6-7, Table II
    Spec("g_v", 50.0, "velocity gain g_v in 1/s (eqs 6-7, Table II)", 0.0, 1e4, lo_open=True,
       takes=CONTROLLER_LEARNER),
    Spec("g_e", 50.0, "position gain g_e in 1/s^2 (eqs 6-7, Table II)", 0.0, 1e4, lo_open=True,
       takes=CONTROLLER_LEARNER),
    Spec("h_error", 0.0, "relative error on H in the controller's model (case 4: 0.01)", -1.0, 1.0,
       takes=CONTROLLER),
    Spec("predictor", "none", "controller: none, or smith: the torque is computed for the state "
       "predicted at the time it will act, t_k + assumed_delay, from the measured state and the "
       "commands in flight (a Smith predictor on the linearised loop, eqs 6-7)",
       choices=PREDICTORS, takes=CONTROLLER),
    Spec("assumed_delay", -1.0, "controller, learner: the loop delay in s the predictor, the "
       "compensation law (evaluated at the time u acts) and ga_delayed's judging assume; -1: "
       "the simulated delay's mean, loop_delay + loop_delay_jitter / 2 (known)", -1.0, 1.0,
       takes=CONTROLLER_LEARNER),
    Spec("torque_limit", 500.0, "joint torque saturation of the controller in N m", 0.0, 1e6,
       lo_open=True, takes=CONTROLLER),
    # the outer loop, section 3.2, Table II
    Spec("compensation", "learner", "source of u: the learner chosen by 'learner', or none "
       "(u = 0); 'ga' is read as 'learner' (bags and files of version 0.1)",
       choices=COMPENSATIONS, takes=("learner", "recorder")),
    Spec("learner", "ga", "the friction learner: ga (the paper's, section 3.2), ga_regression (a "
       "GA judged by the friction residual over all recorded samples), rls (recursive least "
       "squares), adaptive (Lyapunov adaptive law), rls_extended (rls over eq 12 plus a "
       "Stribeck term and position harmonics), dob (a disturbance observer on the "
       "friction residual of eq 14, model-free), rls_dob (rls's static model with that "
       "observer on what it lacks), ga_delayed (the paper's GA judging each candidate at the "
       "sample its torque acts on, assumed_delay later)", choices=LEARNERS, takes=LEARNER),
    # the law that turns an estimate into u (core/compensation.py); the learner applies it,
    # the controller too when it runs degraded on the last estimate
    Spec("compensation_law", "measured", "how u is built from (mu_e, sigma_e): measured (the "
       "paper's, sgn and viscous term of the measured x1dot), desired (of x1d_dot, eq 23), "
       "blend (of (1 - beta) x1dot + beta x1d_dot, beta = compensation_blend), smooth (the "
       "blend's velocity with tanh(v / compensation_smoothing) for sgn)", choices=LAWS,
       takes=CONTROLLER_LEARNER),
    Spec("compensation_blend", 0.5, "blend, smooth: beta of the compensation velocity "
       "(1 - beta) x1dot + beta x1d_dot; 0 measured, 1 desired", 0.0, 1.0, takes=CONTROLLER_LEARNER),
    Spec("compensation_smoothing", 0.005, "smooth: v_eps in m/s of tanh(v / v_eps) in place of "
       "sgn(v)", 0.0, 10.0, lo_open=True, takes=CONTROLLER_LEARNER),
    Spec("compensation_cap", 0.0, "the largest |u| applied, in N (0: no cap)", 0.0, 1e4,
       takes=CONTROLLER_LEARNER),
    Spec("compensation_slew", 0.0, "the largest change of u per second, in N/s (0: no limit)",
       0.0, 1e9, takes=CONTROLLER_LEARNER),
    Spec("population", 100, "population size N (Table II)", 2, 100000, takes=RUN),
    Spec("generations", 50, "number of generations N_gen (Table II)", 1, 100000, takes=RUN),
    Spec("crossover_probability", 0.98, "single-point crossover probability (Table II)", 0.0, 1.0,
       takes=LEARNER),
    Spec("mutation_probability", 0.002, "bitwise mutation probability (Table II)", 0.0, 1.0,
       takes=LEARNER),
    Spec("bits_mu", 12, "N_mu, bits coding mu_e", 1, 30, takes=LEARNER),
    Spec("bits_sigma", 12, "N_sigma, bits coding sigma_e", 1, 30, takes=LEARNER),
    Spec("mu_min", 0.0, "lower bound of mu_e in the search box Omega", 0.0, 100.0, takes=LEARNER),
    Spec("mu_max", 3.0, "upper bound of mu_e in Omega", 0.0, 100.0, takes=LEARNER),
    Spec("sigma_min", 0.0, "lower bound of sigma_e in Omega, N s/m", 0.0, 1000.0, takes=LEARNER),
    Spec("sigma_max", 3.0, "upper bound of sigma_e in Omega, N s/m", 0.0, 1000.0, takes=LEARNER),
    Spec("elitism", False, "copy the best individual of each generation into the next",
       takes=LEARNER),
    Spec("delta1", 1.0, "fitness scale delta_1 of E_t in N (eq 19)", 0.0, 1e6, lo_open=True,
       takes=LEARNER),
    Spec("delta2", 0.01, "fitness scale delta_2 of E_n in N (eq 19)", 0.0, 1e6, lo_open=True,
       takes=LEARNER),
    Spec("fitness_indexing", "paper", "time index of the errors in E_t (eq 17): paper (k+1) or held "
       "(k, consistent with the held torque); residual (ga_delayed only): E_t = |u + f_t| with "
       "f_t reconstructed by eq 14 from the torque the plant reports", choices=INDEXINGS,
       takes=LEARNER),
    # the learners beside the paper's GA (docs/learners.md)
    Spec("learner_torque", "recomputed", "rls, ga_regression, rls_extended, dob, rls_dob: the "
       "joint torque over a sample in the friction residual of eq 14: recomputed (from the "
       "controller's law, eqs 6-7, and u, as applied without delay or prediction) or measured "
       "(the effort the plant reports with each joint state: what acted, delays included)",
       choices=TORQUES, takes=LEARNER),
    Spec("regression_v_min", 0.01, "rls, ga_regression: samples whose measured |x1dot| at either "
       "end is below this (m/s), or whose velocity changes sign, are left out of the friction "
       "regression (stick, breakaway)", 0.0, 10.0, takes=LEARNER),
    Spec("regression_instruments", "none", "rls, rls_dob, rls_extended: none (least squares on "
       "the measured regressor, biased under noise in the velocity it holds) or reference "
       "(instrumental variables: the reference motion's regressor, |f_n^d| sgn(x1d_dot) and "
       "x1d_dot, which the noise does not touch; samples gated on the reference's speed)",
       choices=("none", "reference"), takes=LEARNER),
    Spec("rls_forgetting", 1.0, "rls: forgetting factor lambda per regression sample (1: none)",
       0.5, 1.0, takes=LEARNER),
    Spec("rls_p0", 100.0, "rls: initial covariance P(0) = p0 I of the estimate (mu_e, sigma_e)",
       0.0, 1e12, lo_open=True, takes=LEARNER),
    Spec("interval_level", 0.95, "rls, rls_dob, rls_extended: level of the stated "
       "interval mu_e +- z se_mu, sigma_e +- z se_sigma (summary.json's estimate)", 0.5, 0.999,
       takes=LEARNER),
    Spec("rga_selection", "tournament", "ga_regression: selection of parents, tournament (of two) "
       "or roulette (fitness-proportional, as the paper's GA)", choices=SELECTIONS,
       takes=LEARNER),
    Spec("rga_mutation_probability", 0.05, "ga_regression: bitwise mutation probability (the "
       "paper's 0.002 lets the population collapse early on the valley of the residual)",
       0.0, 1.0, takes=LEARNER),
    Spec("rga_elitism", True, "ga_regression: copy the best individual into the next generation",
       takes=LEARNER),
    Spec("extended_stribeck_velocity", 0.01, "rls_extended: v_s in m/s of its Stribeck term "
       "s exp(-(v/v_s)^2)", 0.0, 10.0, lo_open=True, takes=LEARNER),
    Spec("extended_wavelength", 0.1, "rls_extended: wavelength in m along x1 of its position "
       "harmonics", 0.0, 100.0, lo_open=True, takes=LEARNER),
    Spec("observer_cutoff", 50.0, "dob, rls_dob: bandwidth f_c in Hz of the observer's Q filter "
       "(first order, alpha = 1 - exp(-2 pi f_c dt))", 0.0, 250.0, lo_open=True, takes=LEARNER),
    Spec("adaptive_lambda", 5.0, "adaptive: lambda in 1/s of the tracking error s = edot + lambda e "
       "(below g_v, so the error dynamics stay strictly positive real)", 0.0, 1e4,
       lo_open=True, takes=LEARNER),
    Spec("adaptive_gamma_mu", 5.0, "adaptive: adaptation gain Gamma of mu_e, in 1/(N m)",
       0.0, 1e9, takes=LEARNER),
    Spec("adaptive_gamma_sigma", 5e4, "adaptive: adaptation gain Gamma of sigma_e, in s/(m^2 kg)",
       0.0, 1e9, takes=LEARNER),
    # a node's own: wall-clock timeouts, paths, pacing (not parameters of the run)
    Spec("startup_timeout", 30.0, "wall seconds a node waits for its peers at start (the plant: "
       "also for the nodes of wait_for) before it gives up", 0.1, 3600.0, takes=RUN + ("player",),
       node_only=True),
    Spec("command_timeout", 5.0, "wall seconds a node waits, once the run has begun, for the next "
       "message of its peers before it gives up (the recorder then closes its bag as incomplete; "
       "above the 2.5 s for which Fast DDS holds a publisher whose reliable subscriber died, "
       "measured: docs/faults.md)", 0.01, 3600.0, takes=RUN, node_only=True),
    Spec("free_running", False, "plant, controller, learner: the loop as hardware runs it: the "
       "plant steps at the wall clock every dt and applies the newest command that has arrived "
       "(its arrival time splits the step), never waiting; the controller and the learner "
       "answer the newest measurement, the recorder yields them the cores (nice 10); false: "
       "the lock-step (the plant waits for each command)", takes=RUN, node_only=True),
    Spec("free_running_apply", "arrival", "plant, free running: when a command that arrived "
       "takes effect: arrival (from its wall-clock arrival, the sample split there, as the "
       "loop_delay model does) or cycle (from the start of the next sample, as a ros2_control "
       "hardware interface writes its command once a cycle)", choices=("arrival", "cycle"),
       takes=PLANT, node_only=True),
    Spec("real_time_factor", 0.0, "plant: 0 as fast as the graph can; 1.0 samples paced to the wall "
       "clock at 1/dt", 0.0, 100.0, takes=PLANT, node_only=True),
    Spec("wait_for", "learner,controller", "the nodes of the graph the run waits for: the plant for "
       "their ready announcements before sample 0; with 'recorder' in it, the learner and the "
       "controller also wait until the recorder subscribes each of their topics (a writer that "
       "has not matched its reader yet would lose the first samples)", takes=LOCK_STEP,
       node_only=True),
    Spec("wait_for_viewer", False, "plant, controller, learner: before sample 0, also wait until "
       "the viewer (nodes/viewer.py) subscribes each lock-step stream the node publishes "
       "(it does while a client is connected; frictionga run --live --live-wait S sets it when a "
       "client came: the view then shows the run from sample 0); a start-up wait only, the "
       "samples are the same", takes=LOCK_STEP, node_only=True),
    Spec("progress_period", 60.0, "plant: simulated seconds between progress lines in the log",
       0.01, 1e6, takes=PLANT, node_only=True),
    Spec("compensation_timeout", 0.5, "controller: wall seconds to wait for u(k) from the learner, "
       "from when the learner's inputs for k are in, before running degraded on its last "
       "best-fit estimate", 0.001, 3600.0, takes=CONTROLLER,
       node_only=True),
    Spec("path", "", "recorder: bag folder to create; empty: bags/<case>_<date-time>",
       takes=("recorder",), node_only=True),
    Spec("bag", "", "player: the rosbag2 folder to play", takes=("player",), node_only=True),
    Spec("rate", 1.0, "player: playback speed relative to the recorded simulated time; 0: as fast "
       "as possible", 0.0, 1000.0, takes=("player",), node_only=True),
    Spec("topics", "", "player: comma-separated topics to play; empty: every topic of the graph",
       takes=("player",), node_only=True),
    Spec("start_offset", 0.0, "player: recorded seconds to skip from the bag's start (ros2 bag "
       "play --start-offset)", 0.0, 1e6, takes=("player",), node_only=True),
    Spec("loop", False, "player: play the bag again from start_offset when it ends, until "
       "stopped (ros2 bag play --loop); the played clock restarts with it", takes=("player",),
       node_only=True),
    Spec("wait_for_subscribers", 0, "player: subscribers of the first played topic to wait for "
       "before playing", 0, 100, takes=("player",), node_only=True),
    Spec("wait_for_all_topics", False, "player: wait for wait_for_subscribers subscribers of "
       "every played topic, not only the first (to re-record a playback)",
       takes=("player",), node_only=True),
    Spec("port", 8765, "viewer: TCP port of its Foxglove WebSocket server (ws://host:port); 0: a "
       "free port, logged", 0, 65535, takes=("viewer",), node_only=True),
    Spec("host", "127.0.0.1", "viewer: address its server binds to (127.0.0.1: this machine only; "
       "0.0.0.0: every interface)", takes=("viewer",), node_only=True),
    Spec("client_backlog", 1024, "viewer: messages queued for each client; a client that reads "
       "slower loses its oldest (the run never waits for a client)", 1, 1_000_000,
       takes=("viewer",), node_only=True),
]}
