# fo-quad montecarlo seed 0: fopid/1 unstable (angular rate beyond 1000 rad/s at t=0.028 s)
# replay: fo-quad sim --config fopid_1.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 0.20151345183278613
  tau: 0.109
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
  initial_yaw: 3.141592653589793
  yaw_source: desired
  max_tilt: 1.5707963267948966
  u1_min: null
  u1_max: null
  disturbances:
  - kind: gust
    channel: 1
    rms: 0.08782781030127951
    seed: 4
  - kind: gust
    channel: 2
    rms: 0.4315894611749433
    seed: 5
  - kind: gust
    channel: 3
    rms: 0.27073061012454586
    seed: 6
  plant:
    m: 0.6683530307645104
    Ix: 0.007408281561041342
    Iy: 0.00436983322743581
    Iz: 0.013613901164327992
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 1
