# fo-quad montecarlo seed 0: lqr_tuned/158 unstable (position beyond 100.0 m at t=0.676 s)
# replay: fo-quad sim --config lqr_tuned_2.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 4.274345248638334
  tau: 0.05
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
    rms: 0.46469225272915515
    seed: 475
  - kind: gust
    channel: 2
    rms: 0.1621709367253527
    seed: 476
  - kind: gust
    channel: 3
    rms: 0.15998051172514316
    seed: 477
  plant:
    m: 0.687787203834361
    Ix: 0.007058391656117112
    Iy: 0.00562845551239119
    Iz: 0.014027351341392356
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
  seed: 158
