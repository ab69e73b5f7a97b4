# fo-quad montecarlo seed 0: rbf_adfobc/83 RMSE 0.562323 m
# replay: fo-quad sim --config rbf_adfobc_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 4.635698102298974
  tau: 0.114
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.005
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
    rms: 0.42297867196602035
    seed: 250
  - kind: gust
    channel: 2
    rms: 0.06832600394332938
    seed: 251
  - kind: gust
    channel: 3
    rms: 0.3737930876125428
    seed: 252
  plant:
    m: 0.41033827107711374
    Ix: 0.007528292166484219
    Iy: 0.005324180937905412
    Iz: 0.00951023716385188
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 83
