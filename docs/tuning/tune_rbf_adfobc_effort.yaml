# fo-quad tune --config docs/tuning/tune_rbf_adfobc_effort.yaml
# Our RBF-ADFOBC variant's four gains on the four Table 19 cells, cost = RMSE + 0.05 x mean
# control RMS (u1..u4): tracking and effort together. The result: rbf_adfobc_tuned_effort.yaml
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
  u_weight: 0.05
  optimizer: de
  generations: 20
  population: 32
  seed: 0
