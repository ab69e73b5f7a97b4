# fo-quad montecarlo seed 0: rbf_adfobc_tuned/128 unstable (angular rate beyond 1000 rad/s at t=0.45 s)
# replay: fo-quad sim --config rbf_adfobc_tuned_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 0.9898566694507216
  tau: 0.081
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.013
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
    rms: 0.30495370811198763
    seed: 385
  - kind: gust
    channel: 2
    rms: 0.041107079636412636
    seed: 386
  - kind: gust
    channel: 3
    rms: 0.31818893772247087
    seed: 387
  plant:
    m: 0.5448934654818516
    Ix: 0.005742076767249587
    Iy: 0.006623570006066456
    Iz: 0.007959136724333788
  gains:
    k_pos: 6.112982019234598
    k_att: 18.892950123364056
    filter_pos: 140.19965848616815
    filter_att: 233.9693028409884
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 128
