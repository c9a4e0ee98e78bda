"""Stage 4 (codegen): the sampled controller as a plain C struct, `c/<robot>_controller.{h,c}`.

    <robot>_controller_t c;
    <robot>_controller_init(&c);                       /* the default controller, the description's settings */
    <robot>_controller_step(&c, y, ref, tau);          /* one sample; 0 on success */

The struct holds the state z, the settings theta (both laid out as the kind's step
Function's `z` and `theta`, model.json "controller"."step"; each kind has its own
layout and sizes, the arrays hold the largest), the controller kind and the CasADi
work arrays: no heap, no globals, so two controllers can run side by side.  `init`
copies the resolved settings of model.json; `step` calls the CasADi-generated
`<robot>_<kind>_step` and keeps z_next.  The C is rendered from templates/controller.{h,c}.j2, like
the package's Python sources; this module computes what they are filled with.
"""

from __future__ import annotations

from collections.abc import Callable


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
    """Sizes and field offsets: unprefixed for the first registered controller's layout (adaptive's, which
    known and pd_gravity share), `<ROBOT>_<KIND>_...` for each controller with a layout of its own."""
    first = step["controllers"][0]
    lines = [f"#define {up}_NZ_{first.upper()} {_size(step['state'][first])}",
             *_offsets(step["state"][first], f"{up}_Z"), *_offsets(step["settings"][first], f"{up}_THETA")]
    for kind in step["controllers"]:
        if step["state"][kind] != step["state"][first] or step["settings"][kind] != step["settings"][first]:
            lines += ["", f"#define {up}_NZ_{kind.upper()} {_size(step['state'][kind])}",
                      *_offsets(step["state"][kind], f"{up}_{kind.upper()}_Z"),
                      *_offsets(step["settings"][kind], f"{up}_{kind.upper()}_THETA")]
    return lines


def _header_context(robot: str, n: int, controller: dict) -> dict:
    step = controller["step"]
    up = robot.upper()
    fns = [f"{robot}_{kind}_step" for kind in step["controllers"]]
    return {"robot": robot, "up": up, "n": n, "n_base": len(controller["settings"]["Lambda"]),
            "nz": max(_size(step["state"][kind]) for kind in step["controllers"]),
            "ntheta": max(_size(step["settings"][kind]) for kind in step["controllers"]),
            "max_w": _max_macro(up, [f"{f}_SZ_W" for f in fns]), "max_iw": _max_macro(up, [f"{f}_SZ_IW" for f in fns]),
            "layout_macros": _layout_macros(up, step), "default": step["default"],
            "kinds": ", ".join(f"{up}_{kind.upper()} = {k}" for k, kind in enumerate(step["controllers"]))}


def _max_macro(up: str, names: list[str]) -> str:
    expr = names[0]
    for name in names[1:]:
        expr = f"{up}_MAX({expr}, {name})"
    return expr


ARGUMENTS = {"y": "y", "ref": "ref", "z": "c->z", "theta": "c->theta"}
RESULTS = {"tau": "tau", "z_next": "c->z_next", "stage": "&c->stage", "qmd": "c->qmd", "s": "c->s", "sm": "c->sm"}


def _source_context(robot: str, controller: dict, plant: dict, inputs: list[str], outputs: list[str]) -> dict:
    """`inputs`, `outputs`: the step Functions' names in order (the C API passes them by position)."""
    step = controller["step"]
    kinds = []
    for kind in step["controllers"]:
        theta = [v for name, _ in step["settings"][kind] for v in controller["settings"][name]]
        z = [v for name, _ in step["state"][kind] for v in controller["initial_state"][kind][name]]
        kinds.append({"name": kind, "z": z, "theta": theta, "z_init": _array(z), "theta_init": _array(theta),
                      "ts_offset": _field_offsets(step["settings"][kind])["Ts"]})
    return {"robot": robot, "up": robot.upper(), "kinds": kinds, "first": kinds[0], "default": step["default"],
            "arguments": [ARGUMENTS[k] for k in inputs], "results": [RESULTS[k] for k in outputs],
            "plant": {key: _array(values) for key, values in plant.items()}}


def controller_files(robot: str, n: int, controller: dict, plant: dict, step_function, c_dir: str,
                     render: Callable[[str, dict], str]) -> dict[str, str]:
    """`step_function`: one of the package's `<robot>_<kind>_step` Functions (they share one signature);
    `plant`: the true P, K, Dm, Bm; `render(template, context)`: templates/ rendered (package_files.py)."""
    source = _source_context(robot, controller, plant, step_function.name_in(), step_function.name_out())
    return {f"{c_dir}/{robot}_controller.h": render("controller.h.j2", _header_context(robot, n, controller)),
            f"{c_dir}/{robot}_controller.c": render("controller.c.j2", source)}
