"""Runtime: simulate a generated package's closed loop (needs casadi and numpy, not sympy).

It stands on the generated package's contract (package.py) and the description's
`[controller]` schema; it imports nothing of the generator.
"""

from ..errors import ConfigError
from .config import controller_config
from .package import load_package
from .references import Constant, FromCallable, Septic, SumOfSines, cosine, sum_of_sines
from .result import SimulationResult
from .simulate import SimulationDiverged, simulate
from .trajectory_file import SampledReference, read_reference
from .verdict import verdict

__all__ = ["simulate", "SimulationResult", "SimulationDiverged", "ConfigError", "controller_config",
           "load_package", "Constant", "SumOfSines", "Septic", "FromCallable", "cosine", "sum_of_sines",
           "SampledReference", "read_reference", "verdict"]
