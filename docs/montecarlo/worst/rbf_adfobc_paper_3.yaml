# fo-quad montecarlo seed 0: rbf_adfobc_paper/3 unstable (angular rate beyond 1000 rad/s at t=0.003 s)
# replay: fo-quad sim --config rbf_adfobc_paper_3.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 2.333528543874623
  tau: 0.02
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.016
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
    rms: 0.36074417009704085
    seed: 10
  - kind: gust
    channel: 2
    rms: 0.26267716123786294
    seed: 11
  - kind: gust
    channel: 3
    rms: 0.15512093777947783
    seed: 12
  plant:
    m: 0.6829056377308412
    Ix: 0.00692133328760746
    Iy: 0.006790236223557576
    Iz: 0.012477492709820142
  gains:
    variant: paper
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 3
