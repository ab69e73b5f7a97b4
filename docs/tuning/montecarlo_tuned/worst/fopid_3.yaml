# fo-quad montecarlo seed 0: fopid/10 unstable (angular rate beyond 1000 rad/s at t=0.029 s)
# replay: fo-quad sim --config fopid_3.yaml
scenario:
  controller: fopid
  beta: 0.5
  payload: 5.887170240398065
  tau: 0.144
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
    rms: 0.07438200611624896
    seed: 31
  - kind: gust
    channel: 2
    rms: 0.4863144069114775
    seed: 32
  - kind: gust
    channel: 3
    rms: 0.4449677778602603
    seed: 33
  plant:
    m: 0.6659208093026101
    Ix: 0.00797654658651042
    Iy: 0.004414554520394592
    Iz: 0.013655843246991742
  gains: {}
  window:
  - 0.0
  - 30.0
  divergence_bound: 100.0
  seed: 10
