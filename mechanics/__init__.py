"""The station boom crane of the paper: parameters, substructures, splits, actuator, generated equations.

Nothing here imports sympy at run time: `hybridlab.mechanics.derive` (sympy) writes
`hybridlab.mechanics.generated`, which the solvers and nodes import.
"""
