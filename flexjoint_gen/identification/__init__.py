"""Identification: an arm's measurement logs -> its base parameters, a physically consistent body set,
friction, joint stiffness and motor side; and the exciting trajectories that make such logs.

Stages, one module each, in order: `log` (CSV reading and validation), `signals` (repeated rows,
uniform grid, zero-phase filter, derivatives), `observation` (the regressor's rigid base columns +
friction + offsets), `least_squares` (OLS/WLS and statistics), `consistent` (log-Cholesky fit with
ipopt), `stiffness` (K, D_m, B_m, motor Coulomb), `outputs` (identified.json/.toml, validation.json,
torques.png); `identify.py` runs them.  `excite` makes exciting trajectories, `synthetic` messy
logs of a generated package's plant.  Needs SciPy (the `identify` extra).
"""
