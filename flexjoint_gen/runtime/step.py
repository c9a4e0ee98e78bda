"""One sample of the closed loop as one CasADi Function: the package's controller step, then the plant.

    (x_k, c_k, ref_k, par) -> (x_{k+1}, c_{k+1}, log_k)

x = [q, q', q_m, q_m'] is the plant state, c the controller state z of the
package's `<robot>_<controller>_step` (its own layout, model.json; for the two-stage
controllers xi, P^, K_l^, K_m^, stage), ref_k the five derivatives of q_d at t_k, par = [P, K, theta]: the
true plant parameters and the controller's settings theta, so that one
compiled Function serves every tuning and every perturbed plant.  The
controller (its stage choice, torque and Euler updates live in the generated
step Function) is evaluated once per sample and its torque held (zero-order
hold) while the plant eqs 1-2 are integrated with `substeps` explicit Runge-Kutta steps: by default
ld7, a seven-stage fifth-order method whose stability polynomial is e^z's to z^7 (seven plant evaluations a
step, TABLEAUS: it follows the stiff spring modes at 10 times Tsit5's accuracy, so one step per sample
serves where Tsit5 needs two, runtime/substeps.py), or Tsitouras' fifth-order pair (six evaluations), or
classical RK4 (the integrator of MuJoCo's engine).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..controllers import DEFAULT, ControllerConfig
from .sensors import SensorModel, delay_line, measure

MX = ca.MX
LOG_FIELDS = ("tau", "stage", "qmd", "s", "sm")  # outputs of the step Function that are logged, by their names


@dataclass(frozen=True)
class Layout:
    """Sizes and order of the packed vectors c, par and log, read off the package's contract."""

    n: int
    r: int
    controller_fields: tuple[tuple[str, int], ...]
    setting_fields: tuple[tuple[str, int], ...]

    @classmethod
    def of(cls, pkg, controller: str = DEFAULT) -> "Layout":
        """The layout of `controller`'s step Function (each controller has its own z and theta)."""
        step = pkg.MODEL["controller"]["step"]
        return cls(pkg.N_JOINTS, len(pkg.BASE_PARAMETER_NAMES), tuple((k, s) for k, s in step["state"][controller]),
                   tuple((k, s) for k, s in step["settings"][controller]))

    @property
    def parameter_fields(self) -> tuple[tuple[str, int], ...]:
        return (("P", self.r), ("K", self.n)) + self.setting_fields

    @property
    def log_fields(self) -> tuple[tuple[str, int], ...]:
        return tuple((name, 1 if name == "stage" else self.n) for name in LOG_FIELDS)

    @staticmethod
    def size(fields) -> int:
        return sum(size for _, size in fields)

    @staticmethod
    def split(vector, fields) -> dict:
        out, k = {}, 0
        for name, size in fields:
            out[name] = vector[k:k + size]
            k += size
        return out

    @staticmethod
    def pack(values: dict, fields) -> np.ndarray:
        """The fields' values one after the other, a scalar repeated to its field's size."""
        out, k = np.empty(Layout.size(fields)), 0
        for name, size in fields:
            out[k:k + size] = values[name]  # numpy's broadcasting: a scalar or `size` values
            k += size
        return out


def pack_parameters(layout: Layout, pkg, cfg: ControllerConfig, Ts: float, plant: dict | None = None) -> np.ndarray:
    """The `par` vector: true plant values (description, or `plant` overrides) and theta (with the
    package's TORQUE_LIMIT: the step Functions clip tau to it)."""
    plant = plant or {}
    truth = {"P": plant.get("P", pkg.BASE_PARAMETER_VALUES), "K": plant.get("K", pkg.STIFFNESS)}
    settings = cfg.settings(pkg.MOTOR_INERTIA, pkg.MOTOR_DAMPING, Ts, pkg.TORQUE_LIMIT)
    return Layout.pack(truth | settings, layout.parameter_fields)


def for_controller(cfg: ControllerConfig, controller: str, pkg, plant: dict | None = None) -> ControllerConfig:
    """`cfg.for_controller` with the package's true plant, or `plant`'s P or K overrides, for the
    known-parameter law (the oracle); pd_gravity compensates gravity with the description's model, as a
    user's PD would (it knows neither a payload nor a perturbed plant)."""
    truth = (plant or {}) if controller == "known" else {}
    return cfg.for_controller(controller, truth.get("P", pkg.BASE_PARAMETER_VALUES), truth.get("K", pkg.STIFFNESS))


def rest_at_home(pkg) -> np.ndarray:
    """x at t = 0 of every run: at rest at the description's home pose, motors where the links are."""
    home = np.asarray(pkg.MODEL.get("home", np.zeros(pkg.N_JOINTS)), dtype=float)
    return np.concatenate([home, 0 * home, home, 0 * home])


def initial_controller_state(layout: Layout, cfg: ControllerConfig) -> np.ndarray:
    return Layout.pack(cfg.initial_state(), layout.controller_fields)


# Butcher tableaux: the rows of a, then the weights b, each as (d, m) for a_ij = m_j / d (so RK4 rounds as
# it is usually written, x + h/6 (k1 + 2 k2 + 2 k3 + k4), like examples/closed_loop.c).
# ld7, the default: seven stages computed for this runtime (bench/design_ld7.py re-derives them): every
# order condition up to order five (E. Hairer, S. P. Norsett, G. Wanner, "Solving Ordinary Differential
# Equations I", 2nd ed., Springer 1993, Sec. II.2, Thm. 2.13: b . Phi(t) = 1 / gamma(t) for the 17 rooted
# trees t of order <= 5) and on linear problems order seven (b A^5 1 = 1/720, b A^6 1 = 1/5040: its
# stability polynomial R(z) is the Taylor polynomial of e^z to z^7); among those the smallest
# ||tau_6||^2 + 0.1 ||tau_7||^2 (the error coefficients tau(t) = (b . Phi(t) - 1 / gamma(t)) / sigma(t) of
# the trees of orders 6 and 7; ||tau_6|| = 3.1e-5, Tsit5's 1.4e-4), by IPOPT from seeded random starts.
# Its R does not amplify an undamped oscillation up to h omega = 1.764, and |R(i y) - e^(i y)| = 3.4e-6 at
# y = 0.78 (Tsit5: 3.7e-5, and |R| = 1 + 1.5e-5): the stiff, nearly linear spring modes, which set the
# error of a flexible-joint loop, come out 10 times closer than with Tsit5 at one substep, for 7 plant
# evaluations a step.
# Tsit5: Ch. Tsitouras, "Runge-Kutta pairs of order 5(4) satisfying only the first column simplifying
# assumption", Comput. Math. Appl. 62 (2011) 770-775, Table 1: the fifth-order weights (its seventh stage only
# estimates the error, so six evaluations a step)
TABLEAUS = {
    "ld7": (((1, ()), (1, (0.26701572155394204,)),
             (1, (0.12887747076119827, 0.09512182063300767)),
             (1, (-0.02487820746227162, -0.2734172194104731, 0.7225878210474889)),
             (1, (0.2071077911125546, -0.11671691199823837, -0.10452910625284281, 0.7255124446413123)),
             (1, (0.009879103440690477, 0.27611789388386404, 0.3361853976298335, -0.14993843856062736,
                  0.29869528923464456)),
             (1, (0.08569026445090655, -0.23607156619805778, 0.3977573628909773, 0.3540097470218969,
                  -0.25853426091166326, 0.6571452455988629))),
           (1, (0.07350985516450878, -0.0003805075506731944, 0.2874187811173173, 0.18829944071204396,
                0.15737465600083356, 0.21786283869019016, 0.07591493586577942))),
    "tsit5": (((1, ()), (1, (0.161,)), (1, (-0.008480655492356989, 0.335480655492357)),
               (1, (2.8971530571054935, -6.359448489975075, 4.3622954328695815)),
               (1, (5.325864828439257, -11.748883564062828, 7.4955393428898365, -0.09249506636175525)),
               (1, (5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401,
                    -0.028269050394068383))),
              (1, (0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742, -3.290069515436081,
                   2.324710524099774))),
    "rk4": (((1, ()), (2, (1,)), (2, (0, 1)), (1, (0, 0, 1))), (6, (1, 2, 2, 1))),
}
ORDER = {"ld7": 5, "tsit5": 5, "rk4": 4}
INTEGRATORS = tuple(TABLEAUS)
DEFAULT_INTEGRATOR = "ld7"


def butcher_arrays(integrator: str) -> tuple[np.ndarray, np.ndarray]:
    """TABLEAUS[integrator] as its Butcher matrix A and weights b (for checks of its order and stability)."""
    rows, (d, m) = TABLEAUS[integrator]
    a = np.zeros((len(rows), len(rows)))
    for i, (di, mi) in enumerate(rows):
        a[i, :len(mi)] = np.asarray(mi, dtype=float) / di
    return a, np.asarray(m, dtype=float) / d


def runge_kutta(plant: ca.Function, x, tau, truth: dict, h, substeps: int, integrator: str = DEFAULT_INTEGRATOR):
    """`substeps` explicit Runge-Kutta steps of length h (TABLEAUS[integrator]) with tau held over the whole
    sample; `truth` holds P, K, Dm, Bm.  Each stage's argument x + h sum_j a_ij k_j is one scalar Function
    (`combination`), not a chain of vector operations (which CasADi's C would run as one loop each)."""
    rows, weights = TABLEAUS[integrator]
    size = plant.size1_in("x")

    def f(z):
        return plant(x=z, tau=tau, P=truth["P"], K=truth["K"], Dm=truth["Dm"], Bm=truth["Bm"])["dx"]

    for _ in range(substeps):
        k = []
        for j, row in enumerate(rows):
            k.append(f(combination(f"{integrator}_stage{j + 1}", row, size)(x, h, *k) if row[1] else x))
        x = combination(f"{integrator}_step", weights, size)(x, h, *k)
    return x


_COMBINATIONS: dict[tuple, ca.Function] = {}


def combination(name: str, row: tuple, size: int) -> ca.Function:
    """`name`(x, h, k_1 .. k_s) -> x + h / d (m_1 k_1 + .. + m_s k_s) for row = (d, m), on vectors of `size`
    (SX, built once; a multiplier 1 multiplies nothing)."""
    key = (name, size)
    if key not in _COMBINATIONS:
        d, m = row
        x, h = ca.SX.sym("x", size), ca.SX.sym("h")
        k = [ca.SX.sym(f"k{i + 1}", size) for i in range(len(m))]
        terms = [ki if mi == 1 else mi * ki for mi, ki in zip(m, k) if mi != 0]
        step = h if d == 1 else h / d
        _COMBINATIONS[key] = ca.Function(name, [x, h, *k], [x + step * sum(terms[1:], terms[0])])
    return _COMBINATIONS[key]


# A sample step this small once expanded (the single link: 436-735 instructions, a 4-joint arm at 1 kHz: 2,840-4,589)
# runs as one SX Function in the compiled chunk: 12-29 % less time a sample than its sixteen calls (a plant per stage,
# a combination per stage, the controller), for the same gcc time within 0.3 s.  A larger one keeps its calls: the
# Panda's PD sample expanded (15,933) is 3 % faster but takes gcc 3.5 s instead of 0.6 s.
FLAT_LIMIT = 5000


def sample_step(pkg, controller: str, substeps: int, functions: dict | None = None,
                sensors: SensorModel | None = None, integrator: str = DEFAULT_INTEGRATOR) -> ca.Function:
    """The whole sample (module docstring) for one controller; the switching rule is a setting in theta.

    Built from the package's Functions with every sub-Function call expanded (`functions(inline=True)`,
    the default `functions`): slower to build than the default form, faster in the compiled C the
    engine makes of it.  The call-node form (`pkg.functions()`) is quicker to build for a short VM run.
    A sample of at most FLAT_LIMIT instructions once expanded is returned as one SX Function, without the
    calls of its controller, plant and stage combinations (bit for bit the same results).

    With a non-ideal `sensors` model (sensors.py, made for the run's Ts) the controller sees the
    measurement y instead of x, c is [z; w] (w the sensor state) and ref carries the sample's position
    noise after q_d and its derivatives (5n + 2n); the torque the plant receives is the delayed one.
    """
    fns = pkg.functions(inline=True) if functions is None else functions
    name, layout = pkg.NAME, Layout.of(pkg, controller)
    n = layout.n
    real = sensors is not None and not sensors.ideal
    nz = Layout.size(layout.controller_fields)
    x = MX.sym("x", 4 * n)
    c = MX.sym("c", nz + (sensors.state_size(n) if real else 0))
    ref = MX.sym("ref", 7 * n if real else 5 * n)
    par_vec = MX.sym("par", Layout.size(layout.parameter_fields))
    par = Layout.split(par_vec, layout.parameter_fields)
    theta = par_vec[layout.r + layout.n:]
    if real:
        w = c[nz:]
        y, p, v = measure(sensors, x, ref[5 * n:], w, n, ca.floor)
        out = fns[f"{name}_{controller}_step"](y=y, ref=ref[:5 * n], z=c[:nz], theta=theta)
        applied, buffer = delay_line(sensors, w, out["tau"], n)
        c_next = ca.vertcat(out["z_next"], p, v, buffer)
    else:
        out = fns[f"{name}_{controller}_step"](y=x, ref=ref, z=c, theta=theta)
        applied, c_next = out["tau"], out["z_next"]
    x_next = runge_kutta(fns[f"{name}_plant"], x, applied, par, par["Ts"] / substeps, substeps, integrator)
    log = ca.vertcat(*(out[k] for k in LOG_FIELDS))
    step = ca.Function(f"{name}_{controller}_sample", [x, c, ref, par_vec], [x_next, c_next, log],
                       ["x", "c", "ref", "par"], ["x_next", "c_next", "log"])
    flat = step.expand()  # the same operations in one SX graph, same names
    return flat if flat.n_instructions() <= FLAT_LIMIT else step
