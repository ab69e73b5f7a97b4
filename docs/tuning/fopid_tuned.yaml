# fo-quad tune --config config/tune_fopid.yaml: de 20 x 32, seed 0; cost 0.488315 (mean over 4 scenario(s)); RMSE per scenario [0.468899, 0.494772, 0.481711, 0.50788]
# ros2 run fo_quad position_controller --ros-args --params-file fopid_tuned.yaml   |   fo-quad sim --config fopid_tuned.yaml
position_controller:
  ros__parameters:
    controller: fopid
    fopid.kp: 18.103289292763193
    fopid.ki: 1.4521519515148438
    fopid.kd: 3.765773123732415
    fopid.lam: 0.8163598801141874
    fopid.mu: 0.9968095996087267
attitude_controller:
  ros__parameters:
    controller: fopid
    fopid.kp: 18.103289292763193
    fopid.ki: 1.4521519515148438
    fopid.kd: 3.765773123732415
    fopid.lam: 0.8163598801141874
    fopid.mu: 0.9968095996087267
