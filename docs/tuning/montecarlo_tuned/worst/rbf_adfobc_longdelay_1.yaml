# fo-quad montecarlo seed 0: rbf_adfobc_longdelay/0 unstable (angular rate beyond 1000 rad/s at t=2.943 s)
# replay: fo-quad sim --config rbf_adfobc_longdelay_1.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 4.879621435201635
  tau: 0.137
  delay_channels:
  - 1
  tau_schedule: []
  jitter: 0.018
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
    rms: 0.30331788788358993
    seed: 1
  - kind: gust
    channel: 2
    rms: 0.3647482804919992
    seed: 2
  - kind: gust
    channel: 3
    rms: 0.27181249573271143
    seed: 3
  plant:
    m: 0.5735538165682226
    Ix: 0.00536773899199283
    Iy: 0.004512709864244772
    Iz: 0.007958164876564887
  gains:
    k_pos: 4.0880145058663455
    k_att: 14.274498485751957
    filter_pos: 117.57336844726463
    filter_att: 82.27841844302198
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 0
