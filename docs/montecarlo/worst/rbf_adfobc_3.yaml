# fo-quad montecarlo seed 0: rbf_adfobc/838 RMSE 0.650857 m
# replay: fo-quad sim --config rbf_adfobc_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 5.0436393309192935
  tau: 0.147
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.009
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
    rms: 0.4771840868792776
    seed: 2515
  - kind: gust
    channel: 2
    rms: 0.25275700518689836
    seed: 2516
  - kind: gust
    channel: 3
    rms: 0.35869049142469495
    seed: 2517
  plant:
    m: 0.39861278149190205
    Ix: 0.005730870480760837
    Iy: 0.007785999512852951
    Iz: 0.012921434699892636
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 838
