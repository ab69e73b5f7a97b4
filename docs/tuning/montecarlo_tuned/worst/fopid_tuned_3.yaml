# fo-quad montecarlo seed 0: fopid_tuned/13 unstable (position beyond 100.0 m at t=2.871 s)
# replay: fo-quad sim --config fopid_tuned_3.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 2.581792391687
  tau: 0.145
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.005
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
    rms: 0.2811159211142285
    seed: 40
  - kind: gust
    channel: 2
    rms: 0.12943229658546612
    seed: 41
  - kind: gust
    channel: 3
    rms: 0.12083785704717248
    seed: 42
  plant:
    m: 0.39201423395825574
    Ix: 0.007503434410455553
    Iy: 0.004608807224760905
    Iz: 0.010162828917436546
  gains:
    kp: 18.103289292763193
    ki: 1.4521519515148438
    kd: 3.765773123732415
    lam: 0.8163598801141874
    mu: 0.9968095996087267
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 13
