"""The compact grounded task: atoms as bit positions, states as ints, immutable operators."""
