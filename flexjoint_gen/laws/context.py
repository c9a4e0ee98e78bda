"""Stage 3 (laws): what every law needs, `LawContext`: the regressor Function as SX and the dimensions.

Gains, eps, mu and true parameters are Function inputs, never constants.
Input and output names and their order are the generated package's contract.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

SX = ca.SX

REFERENCE_INPUTS = ("qd", "dqd", "ddqd", "d3qd", "d4qd")


@dataclass(frozen=True)
class LawContext:
    """What every law needs: the regressor Function and the dimensions."""

    name: str
    regressor: ca.Function  # (q, dq, dq_ref, ddq_ref) -> Y, n x r
    n: int
    r: int
    base_values: np.ndarray
    link_damping: np.ndarray

    def fn(self, quantity: str, inputs: dict[str, SX], outputs: dict[str, SX]) -> ca.Function:
        # common-subexpression elimination: Y is called several times with shared arguments
        expressions = ca.cse(list(outputs.values()))
        return ca.Function(f"{self.name}_{quantity}", list(inputs.values()), expressions,
                           list(inputs), list(outputs))

    def vec(self, name: str, size: int | None = None) -> SX:
        return SX.sym(name, self.n if size is None else size)

    def reference_symbols(self) -> dict[str, SX]:
        return {k: self.vec(k) for k in REFERENCE_INPUTS}


def split_state(x: SX, n: int) -> tuple[SX, SX, SX, SX]:
    return x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
