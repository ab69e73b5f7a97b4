# fo-quad montecarlo seed 0: rbf_adfobc_stable/325 unstable (angular rate beyond 1000 rad/s at t=0.87 s)
# replay: fo-quad sim --config rbf_adfobc_stable_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 0.8304491181715772
  tau: 0.144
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
    rms: 0.3491851784948551
    seed: 976
  - kind: gust
    channel: 2
    rms: 0.17724790326923617
    seed: 977
  - kind: gust
    channel: 3
    rms: 0.48069394224724404
    seed: 978
  plant:
    m: 0.48317949355943773
    Ix: 0.007276070866141751
    Iy: 0.004573539169240377
    Iz: 0.011403479272881127
  gains:
    variant: stable
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 325
