# fo-quad tune --config docs/tuning/tune_lqr_effort.yaml: de 20 x 32, seed 0; cost 0.556374 (mean over 4 scenario(s)); RMSE per scenario [0.442948, 0.458421, 0.451506, 0.464732]
# ros2 run fo_quad position_controller --ros-args --params-file lqr_tuned_effort.yaml   |   fo-quad sim --config lqr_tuned_effort.yaml
position_controller:
  ros__parameters:
    controller: lqr
    lqr.q:
    - 968.9319146471789
    - 3.2091384473739155
    - 6.279424186875019
    lqr.r: 10.653349004989618
attitude_controller:
  ros__parameters:
    controller: lqr
    lqr.q:
    - 968.9319146471789
    - 3.2091384473739155
    - 6.279424186875019
    lqr.r: 10.653349004989618
