# fo-quad montecarlo seed 0: rbf_adfobc_longdelay/134 unstable (angular rate beyond 1000 rad/s at t=4.132 s)
# replay: fo-quad sim --config rbf_adfobc_longdelay_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 3.2756818628300612
  tau: 0.132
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
    rms: 0.3287724344587362
    seed: 403
  - kind: gust
    channel: 2
    rms: 0.3036394052343105
    seed: 404
  - kind: gust
    channel: 3
    rms: 0.015886212534195865
    seed: 405
  plant:
    m: 0.6208638324971976
    Ix: 0.005456494402294322
    Iy: 0.004570166583881066
    Iz: 0.00944141226905592
  gains:
    k_pos: 4.0880145058663455
    k_att: 14.274498485751957
    filter_pos: 117.57336844726463
    filter_att: 82.27841844302198
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 134
