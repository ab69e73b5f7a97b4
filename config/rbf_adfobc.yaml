# RBF-ADFOBC with every selectable parameter of Table 2 (the paper's values, the same in
# every channel) and the choices the paper leaves open as documented parameters (docs/rbf_adfobc_reproduction.md).
# `fo-quad sim --config config/rbf_adfobc.yaml` runs it; per-channel overrides go under
# gains.per_channel (channels x, y, z, roll, pitch, yaw), e.g.
#   per_channel: {z: {c1: 3.0}, roll: {beta: 0.1}}
scenario:
  controller: rbf_adfobc
  beta: 0.5                 # fractional order (also gains.beta); in (-1, 1)
  payload: 2.0
  tau: 0.05
  gains:
    # Table 2
    a1: 5.0                 # a of network 1 (a1, a3, ..., a11 in the paper)
    a2: 5.0                 # a of network 2 (a2, a4, ..., a12)
    b1: 1.0
    b2: 1.0
    c1: 5.0                 # c.1 (c11, c31, ...)
    c2: 5.0                 # c.2 (c12, c32, ...)
    gamma1: 10.0
    gamma2: 10.0
    gamma3: 10.0
    nu1: 10.0
    nu2: 10.0
    nu3: 10.0
    h: 2.0
    r: 0.1
    lam: 2.0                # lambda of the compensation system
    eps: 0.01               # rho(z, eps) threshold (Section 5)
    # Choices the paper leaves open, our defaults
    variant: stable         # stable | paper (the literal law)
    tau_hat: 0.05           # the controller's own delay estimate [s]; never the plant's
    fo_n: 5                 # Oustaloup order N (2N+1 pole/zero pairs)
    fo_wb: 0.001            # Oustaloup band [rad/s]
    fo_wh: 1000.0
    fo_start: auto          # caputo (feed z1 - z1(0)) | rl (feed z1) | auto (= caputo)
    rbf_lo: -2.0            # 5 centers evenly on [lo, hi], common width
    rbf_hi: 2.0
    rbf_nodes: 5
    rbf_width: 2.0
    substeps: 10            # Euler substeps of compensator/adaptive states per control period
    theta1_init: 0.0        # initial estimates: network weights theta1, theta3 ...
    theta3_init: 0.0
    theta2_init_scale: 1.0  # ... and m, I estimates as a multiple of the nominal values
    gravity_ff: true        # uz = theta2 (Q + g)
    setpoint_rate: filtered # attitude-setpoint rate: filtered | difference | zero
    setpoint_bandwidth: 50.0
    # Deviations from the literal law ("auto" = the variant's value; stable / paper):
    nominal_coords: auto            # nominal m, I in tau/(2J)            true / false
    gravity_free_compensator: auto  # z compensator without hover thrust  true / false
    rho_term: auto                  # h z1 rho(z2, eps) E in Q            false / true
    fractional_attitude: auto       # fractional term in roll/pitch/yaw   false / true
    compensator: auto               # Pade compensation system            true / true
    estimate_bounds: auto           # projection of m, I estimates        "0.5,2.0" / none
    y1_leak: auto                   # extra leak of y1 [1/s]              20 / 0
    tilt_limit: auto                # tilt the position loop asks [rad]   1.0 / pi/2
