"""Simulation: the GL backend, the agent's collision-checked kinematics and the renderer
(RGB, instance and target masks, depth), each renderer owning its own model data."""
