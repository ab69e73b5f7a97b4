# fo-quad montecarlo --config config/montecarlo.yaml --laws lqr,fopid,rbf_adfobc,rbf_adfobc_stable, seed 0: rbf_adfobc_stable/650 unstable (angular rate beyond 1000 rad/s at t=0.732 s)
# replay: fo-quad sim --config rbf_adfobc_stable_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 5.944852072174811
  tau: 0.121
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
    rms: 0.017786296676329694
    seed: 1951
  - kind: gust
    channel: 2
    rms: 0.2196929000487503
    seed: 1952
  - kind: gust
    channel: 3
    rms: 0.2434340498536734
    seed: 1953
  plant:
    m: 0.4835930475627942
    Ix: 0.006633029704313737
    Iy: 0.007403279302997159
    Iz: 0.00947160507038478
  gains:
    variant: stable
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 0
