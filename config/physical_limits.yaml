# A physically plausible variant: thrust never negative and at most about 4 m g,
# tilt at most 45 degrees.  The paper's numbers are NOT reproduced with these limits.
scenario:
  controller: lqr
  payload: 2.0
  tau: 0.05
  u1_min: 0.0
  u1_max: 20.0
  max_tilt: 0.7853981633974483
