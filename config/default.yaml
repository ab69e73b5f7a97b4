# The default scenario of `fo-quad sim` (and, later, the node graph).
# Every key is optional; the values below are the built-in defaults.
# Units: s, m, rad, N, m/s^2.
scenario:
  controller: rbf_adfobc   # rbf_adfobc | fopid | lqr (both loops)
  beta: 0.5                # fractional order of RBF-ADFOBC, in (-1, 1)
  payload: 2.0             # the paper's payload = constant d3 [m/s^2]
  tau: 0.05                # transport delay [s], multiple of dt
  delay_channels: [1]      # inputs delayed: 1 = thrust path only (the paper's setting, docs/findings.md)
  tau_schedule: []         # a delay that changes in the run: [[t, tau], ...] (from t on, tau)
  jitter: 0.0              # random extra delay per command, up to this [s] (whole dt steps, seeded)
  noise: {}                # measurement noise sigma per state channel, e.g. {x: 0.02, dpsi: 0.05}
  duration: 30.0           # simulated time [s]
  dt: 0.001                # plant RK4 step [s]
  control_dt: 0.001        # control period [s]
  trajectory: helix        # helix | hover | figure8
  initial_position: [0.0, 0.0, 0.0]
  initial_yaw: 0.0         # [rad]; the reference yaw is pi
  yaw_source: desired      # yaw used by the Eq. 15 inversion: desired | measured
  max_tilt: 1.5707963267948966   # tilt limit of the inversion [rad]
  u1_min: null             # thrust limits [N]; null = unlimited (reproduces the paper)
  u1_max: null
  window: [0.0, 30.0]      # metrics window [s]
  divergence_bound: 100.0  # |x|, |y| or |z| beyond this [m] ends the run as unstable
  seed: 0
