# fo-quad montecarlo seed 0: rbf_adfobc/108 RMSE 0.580203 m
# replay: fo-quad sim --config rbf_adfobc_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 3.9321069036228256
  tau: 0.14
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.014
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
    rms: 0.3424050215497677
    seed: 325
  - kind: gust
    channel: 2
    rms: 0.18365070112623438
    seed: 326
  - kind: gust
    channel: 3
    rms: 0.45537916519171423
    seed: 327
  plant:
    m: 0.5481697395724401
    Ix: 0.007243558644543743
    Iy: 0.0070197841901917055
    Iz: 0.010149287644565987
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 108
