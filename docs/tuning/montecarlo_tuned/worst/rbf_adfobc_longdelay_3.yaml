# fo-quad montecarlo seed 0: rbf_adfobc_longdelay/56 RMSE 0.612516 m
# replay: fo-quad sim --config rbf_adfobc_longdelay_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 5.38619061070529
  tau: 0.144
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.004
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
    rms: 0.30193482887037637
    seed: 169
  - kind: gust
    channel: 2
    rms: 0.25758018345132105
    seed: 170
  - kind: gust
    channel: 3
    rms: 0.41635892469011543
    seed: 171
  plant:
    m: 0.3748482501837573
    Ix: 0.006164505839319421
    Iy: 0.0050423591644324
    Iz: 0.014382191816322713
  gains:
    k_pos: 4.0880145058663455
    k_att: 14.274498485751957
    filter_pos: 117.57336844726463
    filter_att: 82.27841844302198
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 56
