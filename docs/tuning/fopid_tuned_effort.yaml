# fo-quad tune --config docs/tuning/tune_fopid_effort.yaml: de 20 x 32, seed 0; cost 0.581571 (mean over 4 scenario(s)); RMSE per scenario [0.510349, 0.517779, 0.528062, 0.533239]
# ros2 run fo_quad position_controller --ros-args --params-file fopid_tuned_effort.yaml   |   fo-quad sim --config fopid_tuned_effort.yaml
position_controller:
  ros__parameters:
    controller: fopid
    fopid.kp: 8.19138237591555
    fopid.ki: 1.5062025841976712
    fopid.kd: 3.3446499825976654
    fopid.lam: 0.7559390955966117
    fopid.mu: 0.8099358101801404
attitude_controller:
  ros__parameters:
    controller: fopid
    fopid.kp: 8.19138237591555
    fopid.ki: 1.5062025841976712
    fopid.kd: 3.3446499825976654
    fopid.lam: 0.7559390955966117
    fopid.mu: 0.8099358101801404
