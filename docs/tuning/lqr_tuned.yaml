# fo-quad tune --config config/tune_lqr.yaml: de 20 x 32, seed 0; cost 0.380567 (mean over 4 scenario(s)); RMSE per scenario [0.348006, 0.409565, 0.351251, 0.413448]
# ros2 run fo_quad position_controller --ros-args --params-file lqr_tuned.yaml   |   fo-quad sim --config lqr_tuned.yaml
position_controller:
  ros__parameters:
    controller: lqr
    lqr.q:
    - 6233.1949684009505
    - 1.8491124993966535
    - 4.448786007875247
    lqr.r: 12.484337331257334
attitude_controller:
  ros__parameters:
    controller: lqr
    lqr.q:
    - 6233.1949684009505
    - 1.8491124993966535
    - 4.448786007875247
    lqr.r: 12.484337331257334
