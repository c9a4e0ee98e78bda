"""Stage 2 (symbolic): `Robot` -> the regressor Y over the base parameters, in SymPy, then as CasADi SX.

    kinematics.py       frames and the passivity-form motion recursion (V, Vr, Ar) of every body
    newton_euler.py     body wrenches and joint-torque columns, linear in the inertial parameters
    regressor.py        Y over the raw parameters (+ link friction) -> `RegressorModel`
    base_parameters.py  Gautier's numerical base parameters (grouping kept as data)
    to_casadi.py        SymPy -> SX: the regressor Function that every law of laws/ calls

`derive(robot, report)` runs them in that order.
"""
