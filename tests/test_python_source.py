"""The SX -> Python printer on small Functions: call nodes, derivative callees, unsupported operations."""

from __future__ import annotations

from functools import partial

import casadi as ca
import numpy as np
import pytest

from flexjoint_gen.codegen.python_source import OPERATIONS, DerivedSource, SxSourcePrinter
from flexjoint_gen.symbolic.to_casadi import UnsupportedExpression


def shared_and_callers() -> dict[str, ca.Function]:
    x = ca.SX.sym("x", 2)
    g = ca.Function("g", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[0] ** 2)], ["x"], ["y"], {"never_inline": True})
    a = ca.Function("a", [x], [ca.jtimes(g(x), x, ca.DM([1.0, 2.0])) + g(2 * x)], ["x"], ["dy"])
    b = ca.Function("b", [x], [3 * g(x)], ["x"], ["z"])
    return {"a": a, "b": b}


def rebuild(package) -> dict[str, ca.Function]:
    """What templates/functions.py.j2 does at load, light form."""
    namespace = {"ca": ca, "partial": partial}
    exec("\n".join(OPERATIONS), namespace)  # noqa: S102 - the printer's own output
    built = {}
    for step in package.steps:
        if isinstance(step, DerivedSource):
            built[step.name] = getattr(built[step.parent], step.method)(step.order)
            continue
        exec(step.body, namespace)  # noqa: S102
        args = [ca.SX.sym(name, size) for name, size in zip(step.input_names, step.input_sizes)]
        options = {"never_inline": True} if step.shared else {}
        outs = namespace[step.builder](built, *(arg.nonzeros() for arg in args))
        built[step.name] = ca.Function(step.name, args, outs, list(step.input_names), list(step.output_names), options)
    return built


def test_sub_functions_are_printed_once_before_their_callers_and_round_trip():
    functions = shared_and_callers()
    package = SxSourcePrinter().package(functions)
    names = [step.name for step in package.steps]
    assert names == ["g", "fwd1_g", "a", "b"] and package.public == ("a", "b")
    assert isinstance(package.steps[1], DerivedSource) and package.steps[1].parent == "g"
    assert [s.name for s in package.functions] == ["a", "b"] and package.steps[0].shared
    built = rebuild(package)
    x = np.array([0.3, -1.2])
    for name, f in functions.items():
        np.testing.assert_allclose(np.array(built[name](x)), np.array(f(x)), rtol=1e-14)
    assert "sin(x[0])" in package.steps[0].body and 'fns["g"].call(' in package.steps[3].body


def test_a_value_used_once_is_nested_in_its_user_and_the_graph_is_the_same():
    x = ca.SX.sym("x", 3)
    shared = ca.sin(x[0]) * x[1]  # used twice: named
    chain = x[2]
    for k in range(40):  # a chain of values used once: nested up to the width, then named
        chain = ca.cos(chain) + k
    f = ca.Function("f", [x], [ca.vertcat(shared + x[2], shared * (x[0] - x[1]), chain)], ["x"], ["y"])
    package = SxSourcePrinter().package({"f": f})
    body = package.steps[0].body
    assert "w0 = mul(sin(x[0]), x[1])" in body and "mul(w0, sub(x[0], x[1]))" in body
    assert max(len(line) for line in body.splitlines()) < 120
    rebuilt = rebuild(package)["f"]
    assert rebuilt.n_instructions() == f.n_instructions()
    point = np.array([0.3, -1.2, 0.7])
    np.testing.assert_allclose(np.array(rebuilt(point)), np.array(f(point)), rtol=1e-14)


def test_a_call_of_an_unknown_derivative_is_refused():
    x = ca.SX.sym("x", 2)
    h = ca.Function("fwd1_missing", [x], [2 * x], {"never_inline": True})
    with pytest.raises(UnsupportedExpression, match="fwd1_missing"):
        SxSourcePrinter().package({"a": ca.Function("a", [x], [h(x)])})


def test_unsupported_operation_fails_in_one_place():
    x = ca.SX.sym("x")
    with pytest.raises(UnsupportedExpression, match="no Python translation"):
        SxSourcePrinter().package({"a": ca.Function("a", [x], [ca.erf(x)])})
