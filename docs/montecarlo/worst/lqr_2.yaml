# fo-quad montecarlo seed 0: lqr/844 unstable (position beyond 100.0 m at t=1.889 s)
# replay: fo-quad sim --config lqr_2.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 0.4625873684754853
  tau: 0.145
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
  initial_yaw: 0.0
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.4733092083296959
    seed: 2533
  - kind: gust
    channel: 2
    rms: 0.42094795334274643
    seed: 2534
  - kind: gust
    channel: 3
    rms: 0.4211120358860727
    seed: 2535
  plant:
    m: 0.3834449312364694
    Ix: 0.0064800315255472965
    Iy: 0.006267974773511692
    Iz: 0.013998536899985994
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 844
