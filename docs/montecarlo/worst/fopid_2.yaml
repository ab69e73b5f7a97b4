# fo-quad montecarlo seed 0: fopid/940 unstable (angular rate beyond 1000 rad/s at t=0.027 s)
# replay: fo-quad sim --config fopid_2.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 3.716962100389442
  tau: 0.077
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.012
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
  initial_yaw: 3.141592653589793
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.37055160503364987
    seed: 2821
  - kind: gust
    channel: 2
    rms: 0.3541605965317971
    seed: 2822
  - kind: gust
    channel: 3
    rms: 0.011085835006953648
    seed: 2823
  plant:
    m: 0.5010993706929322
    Ix: 0.0043663438136598955
    Iy: 0.007600467375791086
    Iz: 0.011119018256279973
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 940
