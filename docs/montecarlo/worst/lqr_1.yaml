# fo-quad montecarlo --config config/montecarlo.yaml --laws lqr,fopid,rbf_adfobc,rbf_adfobc_stable, seed 0: lqr/987 unstable (angular rate beyond 1000 rad/s at t=1.89 s)
# replay: fo-quad sim --config lqr_1.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 5.960394803965528
  tau: 0.083
  delay_channels:
  - 1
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
    rms: 0.37433762391651243
    seed: 2962
  - kind: gust
    channel: 2
    rms: 0.13370192675749804
    seed: 2963
  - kind: gust
    channel: 3
    rms: 0.32493709279227173
    seed: 2964
  plant:
    m: 0.614358830520344
    Ix: 0.007149596068928698
    Iy: 0.007203968544053591
    Iz: 0.014032640262934042
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 0
