# fo-quad montecarlo seed 0: fopid_effort/26 unstable (position beyond 100.0 m at t=5.707 s)
# replay: fo-quad sim --config fopid_effort_2.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 2.9330762167755595
  tau: 0.148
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
  initial_yaw: 3.141592653589793
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.09147166233785936
    seed: 79
  - kind: gust
    channel: 2
    rms: 0.48150957006213363
    seed: 80
  - kind: gust
    channel: 3
    rms: 0.4004585183043045
    seed: 81
  plant:
    m: 0.4004930612164351
    Ix: 0.006522304775219263
    Iy: 0.005096627551055202
    Iz: 0.013282527792698059
  gains:
    kp: 8.19138237591555
    ki: 1.5062025841976712
    kd: 3.3446499825976654
    lam: 0.7559390955966117
    mu: 0.8099358101801404
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 26
