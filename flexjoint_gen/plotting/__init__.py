"""Plotting: paper-style figures of a simulation (figures.py) and sweep summaries (sweep_figures.py).

matplotlib with the Agg backend, never `plt.show()`.  It reads results by
their attributes and imports nothing else of flexjoint_gen, so the runtime's
`SimulationResult.plot` can hand off to it.
"""
