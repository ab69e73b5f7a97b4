# fo-quad tune --config docs/tuning/tune_lqr_effort.yaml
# LQR's weights on the four Table 19 cells, cost = RMSE + 0.05 x mean control RMS (u1..u4): tracking and effort
# together. The result: lqr_tuned_effort.yaml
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
  u_weight: 0.05
  optimizer: de
  generations: 20
  population: 32
  seed: 0
