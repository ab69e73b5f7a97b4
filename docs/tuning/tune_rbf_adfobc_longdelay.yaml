# fo-quad tune --config docs/tuning/tune_rbf_adfobc_longdelay.yaml
# tune_rbf_adfobc_robust.yaml on a fleet of long delays: our variant's four gains, same ranges,
# on 24 vehicles drawn as `fo-quad montecarlo --seed 1 --config ...` draws them with the delay
# on the thrust in [0.10, 0.15] s instead of [0, 0.15] s (mass, inertia, payload, gusts and
# jitter as the study's defaults). The vehicles the other fleet tunes lose all have a delay
# above 0.09 s. Checked on the study's own seed 0 with its whole delay range
# (docs/tuning/montecarlo_tuned.yaml). The tune took 791.0 s with --jobs 2.
tune:
  law: rbf_adfobc
  params:
    k_pos: [1.0, 16.0, log]
    k_att: [5.0, 80.0, log]
    filter_pos: [10.0, 160.0, log]
    filter_att: [15.0, 240.0, log]
  samples: {count: 24, seed: 1, tau: [0.10, 0.15]}
  optimizer: de
  generations: 12
  population: 32
  seed: 0
