# fo-quad montecarlo seed 0: rbf_adfobc_minimax/149 unstable (angular rate beyond 1000 rad/s at t=0.5 s)
# replay: fo-quad sim --config rbf_adfobc_minimax_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 0.8303714860568658
  tau: 0.121
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.002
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
    rms: 0.166072645819883
    seed: 448
  - kind: gust
    channel: 2
    rms: 0.27957795711293304
    seed: 449
  - kind: gust
    channel: 3
    rms: 0.02774684273592737
    seed: 450
  plant:
    m: 0.42632370364726424
    Ix: 0.005812023221019928
    Iy: 0.006889484701670405
    Iz: 0.007946343053088221
  gains:
    k_pos: 4.058404286519567
    k_att: 21.452038119782753
    filter_pos: 76.94748322551382
    filter_att: 81.42147959146865
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 149
