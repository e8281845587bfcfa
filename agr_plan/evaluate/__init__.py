"""Simulation of episodes, the returns table and goal-entropy figures (DESIGN §7)."""
