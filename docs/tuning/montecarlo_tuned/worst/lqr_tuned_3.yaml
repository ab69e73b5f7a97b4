# fo-quad montecarlo seed 0: lqr_tuned/4 unstable (angular rate beyond 1000 rad/s at t=0.701 s)
# replay: fo-quad sim --config lqr_tuned_3.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 3.4291789843785656
  tau: 0.048
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.015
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
    rms: 0.2971500150998484
    seed: 13
  - kind: gust
    channel: 2
    rms: 0.16895561275356663
    seed: 14
  - kind: gust
    channel: 3
    rms: 0.19580950026408062
    seed: 15
  plant:
    m: 0.5254956441085089
    Ix: 0.007683438139395345
    Iy: 0.007849933810425314
    Iz: 0.010253530493065205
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
  seed: 4
