# fo-quad montecarlo seed 0: rbf_adfobc_robust32/102 unstable (angular rate beyond 1000 rad/s at t=0.58 s)
# replay: fo-quad sim --config rbf_adfobc_robust32_1.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 2.8952257320100374
  tau: 0.091
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.02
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
    rms: 0.04649523003283379
    seed: 307
  - kind: gust
    channel: 2
    rms: 0.12104720107239836
    seed: 308
  - kind: gust
    channel: 3
    rms: 0.40199591052950684
    seed: 309
  plant:
    m: 0.5615796441899596
    Ix: 0.004465299028953237
    Iy: 0.005629406323619762
    Iz: 0.007848491152251464
  gains:
    k_pos: 3.7395898585803398
    k_att: 8.21102660677951
    filter_pos: 35.66821973111041
    filter_att: 213.20760055136202
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 102
