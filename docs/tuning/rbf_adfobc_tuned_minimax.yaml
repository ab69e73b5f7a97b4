# fo-quad tune --config docs/tuning/tune_rbf_adfobc_minimax.yaml: de 12 x 32, seed 0; cost 0.470517 (max over 16 scenario(s), 16 of them Monte Carlo samples of seed 1); RMSE per scenario [0.423611, 0.421228, 0.468088, 0.417559, 0.462685, 0.440705, 0.428153, 0.455135, 0.470517, 0.449085, 0.428098, 0.458043, 0.450953, 0.452273, 0.418282, 0.465246]
# ros2 run fo_quad position_controller --ros-args --params-file rbf_adfobc_tuned_minimax.yaml   |   fo-quad sim --config rbf_adfobc_tuned_minimax.yaml
position_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 4.058404286519567
    rbf_adfobc.k_att: 21.452038119782753
    rbf_adfobc.filter_pos: 76.94748322551382
    rbf_adfobc.filter_att: 81.42147959146865
attitude_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 4.058404286519567
    rbf_adfobc.k_att: 21.452038119782753
    rbf_adfobc.filter_pos: 76.94748322551382
    rbf_adfobc.filter_att: 81.42147959146865
