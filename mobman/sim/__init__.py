"""Simulation: options, plants and integrators, faults and sensors, the control loops, logs,
results and their metrics."""
