# fo-quad montecarlo seed 0: fopid/299 unstable (angular rate beyond 1000 rad/s at t=0.027 s)
# replay: fo-quad sim --config fopid_1.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 1.546626144880093
  tau: 0.059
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
  initial_yaw: 3.141592653589793
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.11831390532055613
    seed: 898
  - kind: gust
    channel: 2
    rms: 0.16903482955645993
    seed: 899
  - kind: gust
    channel: 3
    rms: 0.2781579656549668
    seed: 900
  plant:
    m: 0.6549611683531545
    Ix: 0.005319421214189679
    Iy: 0.004360830863906693
    Iz: 0.00996591013264871
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 299
