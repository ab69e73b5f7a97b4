# fo-quad montecarlo seed 0: rbf_adfobc_paper/2 unstable (angular rate beyond 1000 rad/s at t=0.003 s)
# replay: fo-quad sim --config rbf_adfobc_paper_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 4.023746488161782
  tau: 0.097
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.001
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
    rms: 0.3076925557406269
    seed: 7
  - kind: gust
    channel: 2
    rms: 0.19183877713094172
    seed: 8
  - kind: gust
    channel: 3
    rms: 0.4986049678946055
    seed: 9
  plant:
    m: 0.4663083811908884
    Ix: 0.00593909760817141
    Iy: 0.004465424947136366
    Iz: 0.008682929317736067
  gains:
    variant: paper
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 2
