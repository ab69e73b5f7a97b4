# fo-quad tune --config config/tune_rbf_adfobc.yaml: de 20 x 32, seed 0; cost 0.404878 (mean over 4 scenario(s)); RMSE per scenario [0.389157, 0.407583, 0.400475, 0.422296]
# ros2 run fo_quad position_controller --ros-args --params-file rbf_adfobc_tuned.yaml   |   fo-quad sim --config rbf_adfobc_tuned.yaml
position_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 6.112982019234598
    rbf_adfobc.k_att: 18.892950123364056
    rbf_adfobc.filter_pos: 140.19965848616815
    rbf_adfobc.filter_att: 233.9693028409884
attitude_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 6.112982019234598
    rbf_adfobc.k_att: 18.892950123364056
    rbf_adfobc.filter_pos: 140.19965848616815
    rbf_adfobc.filter_att: 233.9693028409884
