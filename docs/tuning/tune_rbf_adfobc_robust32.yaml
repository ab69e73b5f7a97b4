# fo-quad tune --config docs/tuning/tune_rbf_adfobc_robust32.yaml
# tune_rbf_adfobc_robust.yaml on twice the fleet: our variant's four gains, same ranges, on 32
# vehicles drawn as `fo-quad montecarlo --seed 1` draws them (the first 16 are that tune's 16).
# Seed 1, so that the study's own seed 0 (docs/tuning/montecarlo_tuned.yaml) checks the result
# on vehicles the tune never saw. A generation is 1024 runs of our variant (about 1.5 min on
# 2 cores); the whole tune took 1 164.5 s with --jobs 2.
tune:
  law: rbf_adfobc
  params:
    k_pos: [1.0, 16.0, log]
    k_att: [5.0, 80.0, log]
    filter_pos: [10.0, 160.0, log]
    filter_att: [15.0, 240.0, log]
  samples: {count: 32, seed: 1}
  optimizer: de
  generations: 12
  population: 32
  seed: 0
