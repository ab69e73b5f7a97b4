# fo-quad montecarlo --config config/montecarlo.yaml --laws lqr,fopid,rbf_adfobc,rbf_adfobc_stable, seed 0: lqr/668 unstable (position beyond 100.0 m at t=2.101 s)
# replay: fo-quad sim --config lqr_3.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 0.4787870111491723
  tau: 0.139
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
    rms: 0.016102778627806957
    seed: 2005
  - kind: gust
    channel: 2
    rms: 0.45296330097059206
    seed: 2006
  - kind: gust
    channel: 3
    rms: 0.32472274132956397
    seed: 2007
  plant:
    m: 0.3824522902965527
    Ix: 0.00720989297011442
    Iy: 0.005804541641172828
    Iz: 0.01410460818795762
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 0
