"""Beliefs, bounds, the AND-OR search, and plan trees."""
