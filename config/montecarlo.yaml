# fo-quad montecarlo --config config/montecarlo.yaml
# Every law flies the same seeded samples of an uncertain vehicle (the controllers keep Table 1).
# Every key is optional; the values below are the built-in defaults, except samples (1000 here).
montecarlo:
  samples: 1000            # samples; every law flies each (3 laws: 3000 runs)
  seed: 0                  # same seed, same samples, same results
  laws: [lqr, fopid, rbf_adfobc]   # also rbf_adfobc_stable (the paper's structure), rbf_adfobc_paper (its literal law)
  mass: 0.30               # plant mass factor uniform in 1 +- 0.30
  inertia: 0.30            # each of Ix, Iy, Iz: factor uniform in 1 +- 0.30
  payload: [0.0, 6.0]      # d3 [m/s^2], uniform
  tau: [0.0, 0.15]         # delay on the thrust [s], uniform, rounded to dt
  gust: 0.5                # seeded gusts on d1, d2, d3, each of RMS uniform in [0, 0.5] m/s^2
  jitter: [0.0, 0.02]      # per command, up to J extra delay [s] (J uniform in this range, rounded to dt)
  noise: {}                # measurement noise: largest sigma per state channel, scaled by U(0, 1) per
                           # sample, e.g. {x: 0.02, y: 0.02, z: 0.02, dphi: 0.05, dtheta: 0.05, dpsi: 0.05}
  duration: 30.0           # simulated seconds per run
  dt: 0.001                # plant and control step [s]
  worst: 3                 # worst cases written per law (worst/<law>_<k>.yaml)
  extra: {}                # any other scenario field for every run, e.g. {trajectory: figure8}
  variants: {}             # more laws, each under a label of its own, flown after `laws` on the same samples:
                           # {lqr_tuned: {file: ../docs/tuning/lqr_tuned.yaml}} (law and gains of a file that
                           # fo-quad tune writes; a relative path is from this file's folder), or
                           # {lqr_slow: {law: lqr, gains: {r: 30.0}}} (a law above with other gains)
