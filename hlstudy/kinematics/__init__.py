"""Kinematics of trajectories: strokes, smoothness, power law, force, feature table."""
