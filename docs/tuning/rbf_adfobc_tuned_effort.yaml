# fo-quad tune --config docs/tuning/tune_rbf_adfobc_effort.yaml: de 20 x 32, seed 0; cost 0.482098 (mean over 4 scenario(s)); RMSE per scenario [0.396373, 0.412936, 0.410094, 0.427435]
# ros2 run fo_quad position_controller --ros-args --params-file rbf_adfobc_tuned_effort.yaml   |   fo-quad sim --config rbf_adfobc_tuned_effort.yaml
position_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 5.962240942381035
    rbf_adfobc.k_att: 31.97292901511265
    rbf_adfobc.filter_pos: 143.50397886219298
    rbf_adfobc.filter_att: 91.40700937417516
attitude_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 5.962240942381035
    rbf_adfobc.k_att: 31.97292901511265
    rbf_adfobc.filter_pos: 143.50397886219298
    rbf_adfobc.filter_att: 91.40700937417516
