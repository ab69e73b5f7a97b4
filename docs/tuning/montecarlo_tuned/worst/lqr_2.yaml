# fo-quad montecarlo seed 0: lqr/159 unstable (position beyond 100.0 m at t=1.917 s)
# replay: fo-quad sim --config lqr_2.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 3.9364065376946806
  tau: 0.145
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
    rms: 0.03208814524362236
    seed: 478
  - kind: gust
    channel: 2
    rms: 0.3799233835710923
    seed: 479
  - kind: gust
    channel: 3
    rms: 0.11433024602332093
    seed: 480
  plant:
    m: 0.38045245329276933
    Ix: 0.006978753361424024
    Iy: 0.004763180292747446
    Iz: 0.008174369530892296
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 159
