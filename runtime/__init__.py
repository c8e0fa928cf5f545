"""Numerical half of grainmech (numpy + scipy, never sympy at import time)."""
