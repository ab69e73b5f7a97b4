# fo-quad montecarlo --config config/montecarlo.yaml --laws lqr,fopid,rbf_adfobc,rbf_adfobc_stable, seed 0: rbf_adfobc_stable/138 unstable (angular rate beyond 1000 rad/s at t=0.772 s)
# replay: fo-quad sim --config rbf_adfobc_stable_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 0.2437334791254291
  tau: 0.147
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
    rms: 0.0375986442431826
    seed: 415
  - kind: gust
    channel: 2
    rms: 0.012733044913603886
    seed: 416
  - kind: gust
    channel: 3
    rms: 0.10765145900302803
    seed: 417
  plant:
    m: 0.5804165936363501
    Ix: 0.006345569193752014
    Iy: 0.005917038967583064
    Iz: 0.010214726707561787
  gains:
    variant: stable
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 0
