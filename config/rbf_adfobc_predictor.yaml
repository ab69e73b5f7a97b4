# Our delay-robust variant of RBF-ADFOBC (the default law; not the paper's): every parameter
# it reads, at its default.  `fo-quad sim --config config/rbf_adfobc_predictor.yaml` runs it;
# the controller nodes take the same names as ROS parameters, `rbf_adfobc.<name>`.
# What each part does and what it is worth: docs/rbf_adfobc_reproduction.md, "Our variant".
scenario:
  controller: rbf_adfobc
  beta: 0.5                 # fractional order; acts only with frac_gain > 0
  payload: 2.0
  tau: 0.10                 # the plant's delay; the controller never reads it
  gains:
    variant: predictor      # predictor (ours, default) | stable | paper
    # backstepping and command filters (both loops command-filtered, nothing differentiated)
    k_pos: 4.0              # [1/s] gain of both position steps
    k_att: 20.0             # [1/s] gain of both attitude steps
    filter_pos: 40.0        # [rad/s] filter of the position loop's virtual velocity
    filter_att: 60.0        # [rad/s] filter of the roll and pitch setpoints
    filter_rate: 150.0      # [rad/s] filter of the attitude loop's virtual rates
    filter_yaw: 2.0         # [rad/s] filter of the yaw setpoint (the heading turns smoothly)
    filter_zeta: 1.0        # damping ratio of every command filter
    tilt_limit: 1.3         # [rad] smooth tilt saturation (also capped by the scenario's max_tilt)
    yaw_correction: true    # forces handed to Eq. 15 rotated for the measured yaw
    exact_inversion: true   # Eq. 15 divides by the attitude that makes the force (false: measured)
    # delay: prediction over the controller's own commands, and an online estimate
    tau_hat: 0.05           # [s] initial delay estimate on u1 (the estimate starts here)
    tau_hat_torque: 0.0     # [s] delay assumed on u2..u4 (0: torques not delayed)
    tau_estimation: true    # estimate the thrust delay online
    tau_max: 0.6            # [s] largest delay estimate (delay models evenly on [0, tau_max])
    tau_candidates: 61      # delay models compared
    tau_rate: 4.0           # [1/s] speed of the estimate toward the best model
    tau_memory: 1.0         # [s] memory of the models' residual energy
    tau_contrast: 0.3       # residual contrast below which the estimate holds
    # learning: velocity / rate observers, RBF networks with projection onto a ball
    observer_pos: 20.0      # [1/s] velocity-observer gain
    observer_att: 50.0      # [1/s] rate-observer gain
    learn_pos: 20.0         # learning rate of the position networks
    learn_att: 50.0         # learning rate of the attitude networks
    weight_radius: 15.0     # radius of the weight ball
    rbf_nodes: 5            # Gaussian nodes per network (plus a bias node)
    rbf_lo: -2.0            # centers evenly on [lo, hi] of the axis velocity / rate
    rbf_hi: 2.0
    rbf_width: 2.0
    gamma_mass: 0.0         # mass adaptation gain (0: off; see the report)
    gamma_inertia: 0.0      # inertia adaptation gain (0: off)
    estimate_bounds: auto   # mass / inertia estimates within [0.5, 2] x nominal ('lo,hi')
    theta2_init_scale: 1.0  # initial mass / inertia estimate / nominal
    # fractional term E = (D^beta e - e) exp(-r t) in the position virtual control
    frac_gain: 0.0          # its gain h (0: off, the default; see the report)
    r: 0.1                  # [1/s] its decay
    fo_start: auto          # caputo (feed e - e(0)) | rl (feed e) | auto (= caputo)
    fo_n: 5                 # Oustaloup order N and band [rad/s]
    fo_wb: 0.001
    fo_wh: 1000.0
