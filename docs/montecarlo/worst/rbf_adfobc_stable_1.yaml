# fo-quad montecarlo --config config/montecarlo.yaml --laws lqr,fopid,rbf_adfobc,rbf_adfobc_stable, seed 0: rbf_adfobc_stable/834 unstable (angular rate beyond 1000 rad/s at t=0.545 s)
# replay: fo-quad sim --config rbf_adfobc_stable_1.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 5.955694425943655
  tau: 0.061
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
    rms: 0.048795076446594254
    seed: 2503
  - kind: gust
    channel: 2
    rms: 0.22348240477450965
    seed: 2504
  - kind: gust
    channel: 3
    rms: 0.48277199590657616
    seed: 2505
  plant:
    m: 0.38767670800356047
    Ix: 0.004976583791029967
    Iy: 0.005271257111191346
    Iz: 0.008480617045744316
  gains:
    variant: stable
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 0
