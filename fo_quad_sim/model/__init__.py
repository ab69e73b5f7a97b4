"""The simulated vehicle and its world: dynamics, delay, disturbances, trajectories, scenario."""
