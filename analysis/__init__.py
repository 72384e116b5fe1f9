"""Monolithic solvers, error norms and numerical methods (no sympy at run time)."""
