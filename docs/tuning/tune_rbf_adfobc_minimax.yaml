# fo-quad tune --config docs/tuning/tune_rbf_adfobc_minimax.yaml
# tune_rbf_adfobc_robust.yaml with the worst vehicle as the cost: our variant's four gains, same
# ranges, on the same 16 vehicles of seed 1, but a candidate costs the RMSE of its worst vehicle
# (aggregate: max) instead of the mean over the 16. Checked on the study's own seed 0
# (docs/tuning/montecarlo_tuned.yaml). The tune took 562.0 s with --jobs 2.
tune:
  law: rbf_adfobc
  params:
    k_pos: [1.0, 16.0, log]
    k_att: [5.0, 80.0, log]
    filter_pos: [10.0, 160.0, log]
    filter_att: [15.0, 240.0, log]
  samples: {count: 16, seed: 1}
  optimizer: de
  generations: 12
  population: 32
  seed: 0
  aggregate: max
