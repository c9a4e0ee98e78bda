"""Stage 3 (laws): what every law needs, `LawContext`: the regressor, the forward-dynamics and the D, C, G, bias
Functions as SX, the dimensions and the shared sub-Functions.

Gains, eps, mu and true parameters are Function inputs, never constants.
Input and output names and their order are the generated package's contract.

The regressor, Y P with Y^T s, the inverse dynamics and eq 34 are each built once (`LawContext.shared`) and called by
every law that needs them.  With `inline=False` (the generated package's functions.py) they are
`never_inline` sub-Functions: each law holds call nodes, so the package prints each of them once.
With `inline=True` (the C export) the same calls expand at build time into one flat SX graph per law, and a
law built on `matrix_vec` inputs is an MX graph of matrix operations (its C: a few loops, quick to compile).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca

from .elimination import eliminate

SX = ca.SX

REFERENCE_INPUTS = ("qd", "dqd", "ddqd", "d3qd", "d4qd")

Terms = tuple[dict[str, SX], dict[str, SX]]  # (inputs, outputs) of one Function, by name


@dataclass(frozen=True)
class LawContext:
    """What every law needs: the regressor, forward-dynamics and rigid-body Functions, the dimensions, the shared
    sub-Functions."""

    name: str
    regressor: ca.Function  # (q, dq, dq_ref, ddq_ref) -> Y, n x r, from the symbolic stage
    forward_dynamics: ca.Function  # (q, dq, tau, P) -> ddq of eq 1's rigid part (ABA), from the symbolic stage
    rigid_body: dict[str, ca.Function]  # inertia, coriolis, gravity, bias of eq 1 by recursions (symbolic/recursive.py)
    n: int
    r: int
    inline: bool = False  # True: shared sub-Functions expand into every law (for compiled C) ...
    calls: frozenset[str] = frozenset()  # ... except these quantities, kept as never_inline calls
    _shared: dict[str, ca.Function] = field(default_factory=dict, init=False, repr=False, compare=False)

    def fn(self, quantity: str, inputs: dict[str, SX], outputs: dict[str, SX],
           options: dict | None = None) -> ca.Function:
        # common-subexpression elimination: sub-Functions are called several times with shared arguments
        expressions = eliminate(list(inputs.values()), list(outputs.values()))
        return ca.Function(f"{self.name}_{quantity}", list(inputs.values()), expressions,
                           list(inputs), list(outputs), options or {})

    def shared(self, quantity: str, terms: Callable[[LawContext], Terms]) -> ca.Function:
        """The sub-Function `<robot>_<quantity>` of `terms(ctx)`, built once; `never_inline` unless `inline`
        (and the quantity is not one of `calls`)."""
        if quantity not in self._shared:
            options = {} if self.inline and quantity not in self.calls else {"never_inline": True}
            self._shared[quantity] = self.fn(quantity, *terms(self), options)
        return self._shared[quantity]

    def with_inline(self, inline: bool, calls: frozenset[str] = frozenset()) -> LawContext:
        """The same robot with its own, empty set of shared sub-Functions (inline but `calls`)."""
        return LawContext(self.name, self.regressor, self.forward_dynamics, self.rigid_body, self.n, self.r, inline,
                          frozenset(calls))

    def vec(self, name: str, size: int | None = None) -> SX:
        return SX.sym(name, self.n if size is None else size)

    def matrix_vec(self, name: str, size: int | None = None) -> SX | ca.MX:
        """An input of a law made of elementwise and matrix operations (the identification filters, the
        switching-free steps): MX in the C form (`inline`), whose C is then loops, not one line per scalar;
        SX otherwise."""
        return (ca.MX if self.inline else SX).sym(name, self.n if size is None else size)

    def reference_symbols(self) -> dict[str, SX]:
        return {k: self.vec(k) for k in REFERENCE_INPUTS}


def split_state(x: SX, n: int) -> tuple[SX, SX, SX, SX]:
    return x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
