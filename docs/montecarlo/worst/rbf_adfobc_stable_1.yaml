# fo-quad montecarlo seed 0: rbf_adfobc_stable/73 unstable (position beyond 100.0 m at t=0.692 s)
# replay: fo-quad sim --config rbf_adfobc_stable_1.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 0.42845158232089675
  tau: 0.117
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.007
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
    rms: 0.23771247679386437
    seed: 220
  - kind: gust
    channel: 2
    rms: 0.06493676238656731
    seed: 221
  - kind: gust
    channel: 3
    rms: 0.18304015433532927
    seed: 222
  plant:
    m: 0.373986137539536
    Ix: 0.005453559308832038
    Iy: 0.005857103048171414
    Iz: 0.014374242709790456
  gains:
    variant: stable
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 73
