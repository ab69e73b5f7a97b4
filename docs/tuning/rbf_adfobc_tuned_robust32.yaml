# fo-quad tune --config docs/tuning/tune_rbf_adfobc_robust32.yaml: de 12 x 32, seed 0; cost 0.44358 (mean over 32 scenario(s), 32 of them Monte Carlo samples of seed 1); RMSE per scenario [0.424924, 0.416708, 0.485789, 0.419424, 0.463851, 0.441291, 0.420854, 0.455181, 0.472476, 0.449794, 0.428721, 0.457296, 0.453678, 0.450339, 0.416365, 0.443826, 0.431835, 0.428753, 0.456831, 0.446099, 0.425913, 0.456412, 0.43315, 0.466064, 0.480974, 0.420671, 0.474046, 0.441119, 0.423068, 0.426366, 0.424441, 0.458305]
# ros2 run fo_quad position_controller --ros-args --params-file rbf_adfobc_tuned_robust32.yaml   |   fo-quad sim --config rbf_adfobc_tuned_robust32.yaml
position_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 3.7395898585803398
    rbf_adfobc.k_att: 8.21102660677951
    rbf_adfobc.filter_pos: 35.66821973111041
    rbf_adfobc.filter_att: 213.20760055136202
attitude_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 3.7395898585803398
    rbf_adfobc.k_att: 8.21102660677951
    rbf_adfobc.filter_pos: 35.66821973111041
    rbf_adfobc.filter_att: 213.20760055136202
