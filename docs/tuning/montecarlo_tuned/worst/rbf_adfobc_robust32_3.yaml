# fo-quad montecarlo seed 0: rbf_adfobc_robust32/65 unstable (position beyond 100.0 m at t=4.421 s)
# replay: fo-quad sim --config rbf_adfobc_robust32_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 1.9383221586349073
  tau: 0.139
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.0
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
    rms: 0.2363087644167412
    seed: 196
  - kind: gust
    channel: 2
    rms: 0.44773695357382404
    seed: 197
  - kind: gust
    channel: 3
    rms: 0.22983747663851245
    seed: 198
  plant:
    m: 0.623990740433617
    Ix: 0.006558834792646972
    Iy: 0.004847525404010895
    Iz: 0.008410237418529734
  gains:
    k_pos: 3.7395898585803398
    k_att: 8.21102660677951
    filter_pos: 35.66821973111041
    filter_att: 213.20760055136202
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 65
