# fo-quad montecarlo seed 0: rbf_adfobc/463 RMSE 0.662119 m
# replay: fo-quad sim --config rbf_adfobc_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 5.602976468017836
  tau: 0.14
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.016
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
    rms: 0.13061543392884695
    seed: 1390
  - kind: gust
    channel: 2
    rms: 0.039990573064867696
    seed: 1391
  - kind: gust
    channel: 3
    rms: 0.4549534910010395
    seed: 1392
  plant:
    m: 0.4586050825583979
    Ix: 0.004810352989480841
    Iy: 0.00789486422542016
    Iz: 0.012518535702164707
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 463
