# fo-quad tune --config docs/tuning/tune_rbf_adfobc_longdelay.yaml: de 12 x 32, seed 0; cost 0.46147 (mean over 24 scenario(s), 24 of them Monte Carlo samples of seed 1); RMSE per scenario [0.442554, 0.456818, 0.479935, 0.444015, 0.502618, 0.464474, 0.487223, 0.464418, 0.47432, 0.464634, 0.446486, 0.466322, 0.461901, 0.471311, 0.450388, 0.441651, 0.437019, 0.446368, 0.460184, 0.437797, 0.446464, 0.448583, 0.473434, 0.506352]
# ros2 run fo_quad position_controller --ros-args --params-file rbf_adfobc_tuned_longdelay.yaml   |   fo-quad sim --config rbf_adfobc_tuned_longdelay.yaml
position_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 4.0880145058663455
    rbf_adfobc.k_att: 14.274498485751957
    rbf_adfobc.filter_pos: 117.57336844726463
    rbf_adfobc.filter_att: 82.27841844302198
attitude_controller:
  ros__parameters:
    controller: rbf_adfobc
    rbf_adfobc.k_pos: 4.0880145058663455
    rbf_adfobc.k_att: 14.274498485751957
    rbf_adfobc.filter_pos: 117.57336844726463
    rbf_adfobc.filter_att: 82.27841844302198
