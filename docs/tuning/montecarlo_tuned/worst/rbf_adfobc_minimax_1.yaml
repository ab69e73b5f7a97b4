# fo-quad montecarlo seed 0: rbf_adfobc_minimax/192 unstable (angular rate beyond 1000 rad/s at t=0.436 s)
# replay: fo-quad sim --config rbf_adfobc_minimax_1.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 2.237341531014157
  tau: 0.097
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
    rms: 0.16529393869893572
    seed: 577
  - kind: gust
    channel: 2
    rms: 0.42248934759658624
    seed: 578
  - kind: gust
    channel: 3
    rms: 0.1472015300148607
    seed: 579
  plant:
    m: 0.42773316555793534
    Ix: 0.005608870343438903
    Iy: 0.0073559921975681515
    Iz: 0.008687186532686717
  gains:
    k_pos: 4.058404286519567
    k_att: 21.452038119782753
    filter_pos: 76.94748322551382
    filter_att: 81.42147959146865
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 192
