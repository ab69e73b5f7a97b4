# fo-quad montecarlo seed 0: lqr_tuned/86 unstable (position beyond 100.0 m at t=0.328 s)
# replay: fo-quad sim --config lqr_tuned_1.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 0.6704868918182654
  tau: 0.024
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
    rms: 0.17683885600970695
    seed: 259
  - kind: gust
    channel: 2
    rms: 0.005954869170508914
    seed: 260
  - kind: gust
    channel: 3
    rms: 0.4649537618318392
    seed: 261
  plant:
    m: 0.55937139245139
    Ix: 0.005133224668916064
    Iy: 0.006639457216534439
    Iz: 0.007941561406711579
  gains:
    q:
    - 6233.1949684009505
    - 1.8491124993966535
    - 4.448786007875247
    r: 12.484337331257334
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 86
