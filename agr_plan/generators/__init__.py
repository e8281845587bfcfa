"""Generators of bundled AGR domains at parametrised sizes (text only)."""
