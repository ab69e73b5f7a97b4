# fo-quad montecarlo seed 0: lqr_effort/157 unstable (position beyond 100.0 m at t=1.184 s)
# replay: fo-quad sim --config lqr_effort_1.yaml
scenario:
  controller: lqr
  beta: 0.5
  payload: 5.683669880082251
  tau: 0.097
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.015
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
    rms: 0.1842660314121164
    seed: 472
  - kind: gust
    channel: 2
    rms: 0.2934460433233478
    seed: 473
  - kind: gust
    channel: 3
    rms: 0.0789410478624537
    seed: 474
  plant:
    m: 0.6722855930530305
    Ix: 0.0050427540971112635
    Iy: 0.007478516633463077
    Iz: 0.013650322935429325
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
  seed: 157
