# fo-quad tune --config docs/tuning/tune_rbf_adfobc_robust.yaml
# Our variant's four gains, searched as config/tune_rbf_adfobc.yaml searches them, but on an
# uncertain fleet instead of the four nominal Table 19 cells: 16 vehicles drawn as
# `fo-quad montecarlo --seed 1` draws them (mass and inertia +-30 %, payload 0-6 m/s^2, delay
# 0-0.15 s with jitter, gusts). Cost = mean RMSE over the 16, and a candidate that loses any of
# them is never the result. Seed 1, so that the study's own seed 0 (docs/tuning/montecarlo_tuned.yaml)
# checks the result on vehicles the tune never saw. 12 generations, not 20: a generation is
# 512 runs of our variant here (about 4 min on 2 cores).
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
