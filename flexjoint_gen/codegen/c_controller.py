"""Stage 4 (codegen): the sampled controller as a plain C struct, `c/<robot>_controller.{h,c}`.

    <robot>_controller_t c;
    <robot>_controller_init(&c);                       /* the description's default controller and settings */
    <robot>_controller_step(&c, y, ref, tau);          /* one sample; 0 on success */

The struct holds the state z, the settings theta (both laid out as the kind's step
Function's `z` and `theta`, model.json "controller"."step"; each kind has its own
layout and sizes, the arrays hold the largest), the controller kind and the CasADi
work arrays: no heap, no globals, so two controllers can run side by side.  `init`
copies the resolved settings of model.json; `step` calls the CasADi-generated
`<robot>_<kind>_step` and keeps z_next.
"""

from __future__ import annotations


def _array(values: list[float | None]) -> str:
    """A C initializer; None (model.json's null: no torque limit) is HUGE_VAL, +inf."""
    return "{" + ", ".join("HUGE_VAL" if v is None else repr(float(v)) for v in values) + "}"


def _field_offsets(fields: list) -> dict[str, int]:
    """Each field's offset in the packed vector."""
    offsets, k = {}, 0
    for name, size in fields:
        offsets[name] = k
        k += size
    return offsets


def _offsets(fields: list, prefix: str) -> list[str]:
    offsets = _field_offsets(fields)
    return [f"#define {prefix}_{name.upper()} {offsets[name]}  /* {size} */" for name, size in fields]


def _size(fields: list) -> int:
    return sum(size for _, size in fields)


def _layout_macros(up: str, step: dict) -> list[str]:
    """Sizes and field offsets: unprefixed for the two-stage layout (adaptive, known, pd_gravity),
    `<ROBOT>_<KIND>_...` for each controller with a layout of its own."""
    lines = [f"#define {up}_NZ_ADAPTIVE {_size(step['state']['adaptive'])}",
             *_offsets(step["state"]["adaptive"], f"{up}_Z"), *_offsets(step["settings"]["adaptive"], f"{up}_THETA")]
    for kind in step["controllers"]:
        if step["state"][kind] != step["state"]["adaptive"]:
            lines += ["", f"#define {up}_NZ_{kind.upper()} {_size(step['state'][kind])}",
                      *_offsets(step["state"][kind], f"{up}_{kind.upper()}_Z"),
                      *_offsets(step["settings"][kind], f"{up}_{kind.upper()}_THETA")]
    return lines


def controller_header(robot: str, n: int, controller: dict) -> str:
    step = controller["step"]
    up = robot.upper()
    nz = max(_size(step["state"][kind]) for kind in step["controllers"])
    ntheta = max(_size(step["settings"][kind]) for kind in step["controllers"])
    kinds = ", ".join(f"{up}_{kind.upper()} = {k}" for k, kind in enumerate(step["controllers"]))
    fns = [f"{robot}_{kind}_step" for kind in step["controllers"]]
    max_w = _max_macro(up, [f"{f}_SZ_W" for f in fns])
    max_iw = _max_macro(up, [f"{f}_SZ_IW" for f in fns])
    return "\n".join([
        f"/* The sampled controller of {robot} as a plain C struct (flexjoint_gen; do not edit). */",
        f"#ifndef {up}_CONTROLLER_H", f"#define {up}_CONTROLLER_H", "",
        f'#include "{robot}.h"', "",
        f"#define {up}_N_JOINTS {n}", f"#define {up}_N_BASE {len(controller['settings']['Lambda'])}",
        f"#define {up}_NZ {nz}  /* the largest z of any kind */", f"#define {up}_NTHETA {ntheta}",
        f"#define {up}_MAX(a, b) ((a) > (b) ? (a) : (b))",
        f"#define {up}_CONTROLLER_SZ_W ({max_w})", f"#define {up}_CONTROLLER_SZ_IW ({max_iw})", "",
        "/* sizes and offsets of the fields of z (state) and theta (settings) of each kind */",
        *_layout_macros(up, step), "",
        f"typedef enum {{ {kinds} }} {robot}_controller_kind;", "",
        "typedef struct {",
        f"  {robot}_controller_kind kind;",
        f"  double z[{up}_NZ];          /* the kind's state, e.g. xi, P_hat, Kl_hat, Km_hat, stage (offsets above) */",
        f"  double theta[{up}_NTHETA];  /* the kind's settings: gains, Ts, torque limit, ... (offsets above) */",
        "  int nz;                     /* the size of the kind's z */",
        f"  double z_next[{up}_NZ], stage, qmd[{up}_N_JOINTS], s[{up}_N_JOINTS], sm[{up}_N_JOINTS];",
        f"  casadi_int iw[{up}_CONTROLLER_SZ_IW + 1];",
        f"  casadi_real w[{up}_CONTROLLER_SZ_W + 1];",
        f"}} {robot}_controller_t;", "",
        f"/* The description's settings and initial state for `kind` (its default kind: {robot}_controller_init). */",
        f"void {robot}_controller_init_kind({robot}_controller_t *c, {robot}_controller_kind kind);",
        f"void {robot}_controller_init({robot}_controller_t *c);",
        "/* One sample: y = [q, q', q_m, q_m'] (4n), ref = [q_d, q_d', q_d'', q_d''', q_d''''] (5n) -> tau (n).",
        "   Returns 0 on success, nonzero if the CasADi function failed; z advances only on success. */",
        f"int {robot}_controller_step({robot}_controller_t *c, const double *y, const double *ref, double *tau);",
        "/* The sampling time Ts of the controller's settings (apply tau for Ts seconds, then step again). */",
        f"double {robot}_controller_Ts(const {robot}_controller_t *c);",
        "/* The description's true plant values, to simulate the plant Function in C:",
        "   P (N_BASE), K, Dm, Bm (N_JOINTS each). */",
        f"void {robot}_plant_parameters(double *P, double *K, double *Dm, double *Bm);",
        "", "#endif", ""])


def _max_macro(up: str, names: list[str]) -> str:
    expr = names[0]
    for name in names[1:]:
        expr = f"{up}_MAX({expr}, {name})"
    return expr


ARGUMENTS = {"y": "y", "ref": "ref", "z": "c->z", "theta": "c->theta"}
RESULTS = {"tau": "tau", "z_next": "c->z_next", "stage": "&c->stage", "qmd": "c->qmd", "s": "c->s", "sm": "c->sm"}


def controller_source(robot: str, controller: dict, plant: dict, inputs: list[str], outputs: list[str]) -> str:
    """`inputs`, `outputs`: the step Functions' names in order (the C API passes them by position)."""
    step = controller["step"]
    up = robot.upper()
    kinds = step["controllers"]
    settings = {kind: [v for name, size in step["settings"][kind] for v in controller["settings"][name]]
                for kind in kinds}
    states = {kind: [v for name, size in step["state"][kind] for v in controller["initial_state"][kind][name]]
              for kind in kinds}
    cases = "\n".join(f"    case {up}_{kind.upper()}: fn = {robot}_{kind}_step; break;" for kind in kinds)
    inits = "\n".join(f"  static const double z_{kind}[{len(states[kind])}] = {_array(states[kind])};\n"
                      f"  static const double theta_{kind}[{len(settings[kind])}] = {_array(settings[kind])};"
                      for kind in kinds)
    picks = "\n".join(f"  if (kind == {up}_{kind.upper()}) {{ z0 = z_{kind}; theta0 = theta_{kind}; "
                      f"nz = {len(states[kind])}; ntheta = {len(settings[kind])}; }}" for kind in kinds)
    ts_offsets = {kind: _field_offsets(step["settings"][kind])["Ts"] for kind in kinds}
    ts_cases = "\n".join([f"  if (c->kind == {up}_{kind.upper()}) return c->theta[{ts_offsets[kind]}];"
                          for kind in kinds] + ["  return -1.0;"])
    return f"""/* The sampled controller of {robot} as a plain C struct (flexjoint_gen; do not edit). */
#include <math.h>
#include <string.h>

#include "{robot}_controller.h"

void {robot}_controller_init_kind({robot}_controller_t *c, {robot}_controller_kind kind) {{
{inits}
  const double *z0 = z_adaptive, *theta0 = theta_adaptive;
  int nz = {len(states["adaptive"])}, ntheta = {len(settings["adaptive"])};
{picks}
  memset(c, 0, sizeof *c);
  c->kind = kind;
  c->nz = nz;
  memcpy(c->theta, theta0, ntheta * sizeof *theta0);
  memcpy(c->z, z0, nz * sizeof *z0);
}}

void {robot}_controller_init({robot}_controller_t *c) {{
  {robot}_controller_init_kind(c, {up}_{controller["table"]["default"].upper()});
}}

int {robot}_controller_step({robot}_controller_t *c, const double *y, const double *ref, double *tau) {{
  int (*fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int) = 0;
  switch (c->kind) {{
{cases}
    default: return -1;
  }}
  const casadi_real *arg[{len(inputs)}] = {{{", ".join(ARGUMENTS[k] for k in inputs)}}};
  casadi_real *res[{len(outputs)}] = {{{", ".join(RESULTS[k] for k in outputs)}}};
  int status = fn(arg, res, c->iw, c->w, 0);
  if (status == 0) memcpy(c->z, c->z_next, c->nz * sizeof *c->z);
  return status;
}}

double {robot}_controller_Ts(const {robot}_controller_t *c) {{
{ts_cases}
}}

void {robot}_plant_parameters(double *P, double *K, double *Dm, double *Bm) {{
  static const double p[] = {_array(plant["P"])}, k[] = {_array(plant["K"])};
  static const double dm[] = {_array(plant["Dm"])}, bm[] = {_array(plant["Bm"])};
  memcpy(P, p, sizeof p);
  memcpy(K, k, sizeof k);
  memcpy(Dm, dm, sizeof dm);
  memcpy(Bm, bm, sizeof bm);
}}
"""


def controller_files(robot: str, n: int, controller: dict, plant: dict, step_function, c_dir: str) -> dict[str, str]:
    """`step_function`: one of the package's `<robot>_<kind>_step` Functions (they share one signature);
    `plant`: the true P, K, Dm, Bm."""
    source = controller_source(robot, controller, plant, step_function.name_in(), step_function.name_out())
    return {f"{c_dir}/{robot}_controller.h": controller_header(robot, n, controller),
            f"{c_dir}/{robot}_controller.c": source}
