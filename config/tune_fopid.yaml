# fo-quad tune --config config/tune_fopid.yaml
# FOPID's five gains on the four Table 19 cells (start yaw pi, the convention of its column),
# tuned by differential evolution as one batch a generation.  The result is a ROS parameter
# file for both controller nodes (ros2 run fo_quad position_controller --ros-args --params-file
# fopid_tuned.yaml, and the same for attitude_controller); its header says how to fly it again.
tune:
  law: fopid
  params:                  # name: [low, high] or [low, high, log]
    kp: [0.5, 20.0, log]
    ki: [0.05, 10.0, log]
    kd: [0.2, 10.0, log]
    lam: [0.2, 1.2]
    mu: [0.6, 1.6]
  scenarios:               # each over the defaults (config/default.yaml)
    - {payload: 2.0, tau: 0.05, initial_yaw: 3.141592653589793}
    - {payload: 2.0, tau: 0.10, initial_yaw: 3.141592653589793}
    - {payload: 4.0, tau: 0.05, initial_yaw: 3.141592653589793}
    - {payload: 4.0, tau: 0.10, initial_yaw: 3.141592653589793}
  u_weight: 0.0            # cost = RMSE + u_weight * mean control RMS (mean over the scenarios)
  unstable_penalty: 100.0  # an unstable run costs 100 to 200 (the earlier it fails, the more)
  optimizer: de            # de | pso
  generations: 20
  population: 32
  seed: 0
