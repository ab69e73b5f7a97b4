# FOPID on a Table 19 cell with the conventions that reproduce the paper's FOPID column
# (start yaw = pi, see README "Findings").  Change payload/tau for the other cells.
scenario:
  controller: fopid
  payload: 2.0
  tau: 0.05
  initial_yaw: 3.141592653589793
