"""Simulation of episodes, the returns table and goal-entropy figures (docs/design.md §7)."""
