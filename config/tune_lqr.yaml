# fo-quad tune --config config/tune_lqr.yaml
# LQR's weights (Table 18: Q = diag(1000, 20, 100), R = 3) on the four Table 19 cells.
tune:
  law: lqr
  params:
    q[0]: [10.0, 10000.0, log]
    q[1]: [1.0, 1000.0, log]
    q[2]: [1.0, 1000.0, log]
    r: [0.1, 30.0, log]
  scenarios:
    - {payload: 2.0, tau: 0.05}
    - {payload: 2.0, tau: 0.10}
    - {payload: 4.0, tau: 0.05}
    - {payload: 4.0, tau: 0.10}
  optimizer: de
  generations: 20
  population: 32
  seed: 0
