# fo-quad montecarlo seed 0: lqr_effort/166 unstable (position beyond 100.0 m at t=1.387 s)
# replay: fo-quad sim --config lqr_effort_3.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 4.590161055688723
  tau: 0.058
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
    rms: 0.024008711708951858
    seed: 499
  - kind: gust
    channel: 2
    rms: 0.3281689034182978
    seed: 500
  - kind: gust
    channel: 3
    rms: 0.005942670014592533
    seed: 501
  plant:
    m: 0.46521223477191587
    Ix: 0.007070139945918934
    Iy: 0.00692949244977547
    Iz: 0.014056959408729383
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
  seed: 166
