# fo-quad montecarlo seed 0: fopid/141 unstable (angular rate beyond 1000 rad/s at t=0.028 s)
# replay: fo-quad sim --config fopid_2.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 0.04339932238841704
  tau: 0.093
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.019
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
    rms: 0.29730692533033665
    seed: 424
  - kind: gust
    channel: 2
    rms: 0.05275621039938033
    seed: 425
  - kind: gust
    channel: 3
    rms: 0.29610114589999476
    seed: 426
  plant:
    m: 0.43186719934457724
    Ix: 0.006965047425143984
    Iy: 0.004370370732049849
    Iz: 0.013119383211179732
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 141
