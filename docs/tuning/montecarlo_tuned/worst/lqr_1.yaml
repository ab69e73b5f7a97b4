# fo-quad montecarlo seed 0: lqr/167 unstable (angular rate beyond 1000 rad/s at t=0.738 s)
# replay: fo-quad sim --config lqr_1.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 0.4215123549940001
  tau: 0.048
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.008
  noise: {}
  duration: 30.0
  dt: 0.001
  control_dt: 0.001
  trajectory: helix
  trajectory_params: {}
  initial_position:
  - 0.0
  - 0.0
  - 0.0
  initial_yaw: 0.0
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.18958975247998655
    seed: 502
  - kind: gust
    channel: 2
    rms: 0.4497156912701666
    seed: 503
  - kind: gust
    channel: 3
    rms: 0.32316803956258905
    seed: 504
  plant:
    m: 0.38766412572311787
    Ix: 0.004446148920784309
    Iy: 0.006501273987256403
    Iz: 0.013143338332079658
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 167
