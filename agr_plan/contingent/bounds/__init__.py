"""The bounds of the contingent searches: upper bounds (corners, sawtooth) and lower bounds (alpha vectors)."""
