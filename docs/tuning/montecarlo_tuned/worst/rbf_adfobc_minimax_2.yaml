# fo-quad montecarlo seed 0: rbf_adfobc_minimax/182 unstable (angular rate beyond 1000 rad/s at t=0.486 s)
# replay: fo-quad sim --config rbf_adfobc_minimax_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 1.2780609268142589
  tau: 0.137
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
    rms: 0.05884901788336366
    seed: 547
  - kind: gust
    channel: 2
    rms: 0.11138669797571055
    seed: 548
  - kind: gust
    channel: 3
    rms: 0.45424763829958087
    seed: 549
  plant:
    m: 0.44885645458361545
    Ix: 0.00521402331187625
    Iy: 0.006704995616020719
    Iz: 0.008650145812160975
  gains:
    k_pos: 4.058404286519567
    k_att: 21.452038119782753
    filter_pos: 76.94748322551382
    filter_att: 81.42147959146865
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 182
