# fo-quad tune --config docs/tuning/tune_rbf_adfobc_robust.yaml: de 12 x 32, seed 0; cost 0.444011 (mean over 16 scenario(s), 16 of them Monte Carlo samples of seed 1); RMSE per scenario [0.417013, 0.429375, 0.484604, 0.410944, 0.46694, 0.437357, 0.425124, 0.458799, 0.474896, 0.442665, 0.420047, 0.462041, 0.444621, 0.452917, 0.411212, 0.465628]
# ros2 run fo_quad position_controller --ros-args --params-file rbf_adfobc_tuned_robust.yaml   |   fo-quad sim --config rbf_adfobc_tuned_robust.yaml
position_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 4.482298223708553
    rbf_adfobc.k_att: 13.356168403683359
    rbf_adfobc.filter_pos: 89.63388966366112
    rbf_adfobc.filter_att: 81.68439468483155
attitude_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 4.482298223708553
    rbf_adfobc.k_att: 13.356168403683359
    rbf_adfobc.filter_pos: 89.63388966366112
    rbf_adfobc.filter_att: 81.68439468483155
