# fo-quad montecarlo seed 0: rbf_adfobc_tuned/39 unstable (angular rate beyond 1000 rad/s at t=0.442 s)
# replay: fo-quad sim --config rbf_adfobc_tuned_1.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 1.8755738826070276
  tau: 0.107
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
  initial_yaw: 0.0
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.4505540467114183
    seed: 118
  - kind: gust
    channel: 2
    rms: 0.17087132510306763
    seed: 119
  - kind: gust
    channel: 3
    rms: 0.1194718558456403
    seed: 120
  plant:
    m: 0.4193385130021668
    Ix: 0.006564164742612766
    Iy: 0.006961216608487397
    Iz: 0.008765391004587758
  gains:
    k_pos: 6.112982019234598
    k_att: 18.892950123364056
    filter_pos: 140.19965848616815
    filter_att: 233.9693028409884
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 39
