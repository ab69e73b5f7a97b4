# fo-quad tune --config config/tune_rbf_adfobc.yaml
# Our RBF-ADFOBC variant's four gains (defaults k_pos 4, k_att 20, filter_pos 40, filter_att 60,
# each in the middle of its log range) on the four Table 19 cells, cost = mean RMSE, as
# tune_lqr.yaml and tune_fopid.yaml tune the baselines.
tune:
  law: rbf_adfobc
  params:
    k_pos: [1.0, 16.0, log]
    k_att: [5.0, 80.0, log]
    filter_pos: [10.0, 160.0, log]
    filter_att: [15.0, 240.0, log]
  scenarios:
    - {payload: 2.0, tau: 0.05}
    - {payload: 2.0, tau: 0.10}
    - {payload: 4.0, tau: 0.05}
    - {payload: 4.0, tau: 0.10}
  optimizer: de
  generations: 20
  population: 32
  seed: 0
