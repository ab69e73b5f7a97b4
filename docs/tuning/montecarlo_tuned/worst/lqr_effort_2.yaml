# fo-quad montecarlo seed 0: lqr_effort/124 unstable (position beyond 100.0 m at t=1.208 s)
# replay: fo-quad sim --config lqr_effort_2.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 2.8154450583214548
  tau: 0.083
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
    rms: 0.1937261222287009
    seed: 373
  - kind: gust
    channel: 2
    rms: 0.3774501691824974
    seed: 374
  - kind: gust
    channel: 3
    rms: 0.344469895643087
    seed: 375
  plant:
    m: 0.42549160626541754
    Ix: 0.006207747158580945
    Iy: 0.0056964332479548865
    Iz: 0.01344291122235512
  gains:
    q:
    - 968.9319146471789
    - 3.2091384473739155
    - 6.279424186875019
    r: 10.653349004989618
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 124
