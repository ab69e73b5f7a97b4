# The default params_file of launch/sim.launch.py: it sets nothing.  Give your own
# (params_file:=my.yaml) to set any node parameter the launch arguments do not name.
/**:
  ros__parameters: {}
