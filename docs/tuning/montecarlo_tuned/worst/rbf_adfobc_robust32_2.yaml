# fo-quad montecarlo seed 0: rbf_adfobc_robust32/123 unstable (position beyond 100.0 m at t=3.728 s)
# replay: fo-quad sim --config rbf_adfobc_robust32_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 2.383096925724962
  tau: 0.13
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.013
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
    rms: 0.37201573402644467
    seed: 370
  - kind: gust
    channel: 2
    rms: 0.10048201499497444
    seed: 371
  - kind: gust
    channel: 3
    rms: 0.04240564794299645
    seed: 372
  plant:
    m: 0.562380311914818
    Ix: 0.004907041783018077
    Iy: 0.00455696553328583
    Iz: 0.013433294880972814
  gains:
    k_pos: 3.7395898585803398
    k_att: 8.21102660677951
    filter_pos: 35.66821973111041
    filter_att: 213.20760055136202
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 123
