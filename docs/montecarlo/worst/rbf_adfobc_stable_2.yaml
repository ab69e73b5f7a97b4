# fo-quad montecarlo seed 0: rbf_adfobc_stable/948 unstable (angular rate beyond 1000 rad/s at t=0.867 s)
# replay: fo-quad sim --config rbf_adfobc_stable_2.yaml
scenario:
  controller: rbf_adfobc
  beta: 0.5
  payload: 2.200320661185705
  tau: 0.123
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
    rms: 0.05794839085154674
    seed: 2845
  - kind: gust
    channel: 2
    rms: 0.24033481573389825
    seed: 2846
  - kind: gust
    channel: 3
    rms: 0.08750319552515068
    seed: 2847
  plant:
    m: 0.4036104431980557
    Ix: 0.005816972945393171
    Iy: 0.005071105779336703
    Iz: 0.008655819870522071
  gains:
    variant: stable
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 948
