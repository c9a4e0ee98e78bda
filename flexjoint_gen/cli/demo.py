"""`make demo`: generate the paper's single-link controller and simulate both of its cases.

Writes under OUT/: generated/single_link/ (the freshly generated package),
regulation/ and tracking/ (metrics.json, log.csv and the paper's figures for
the adaptive controller), and metrics.md / metrics.json: the adaptive,
known-parameter and PD + gravity controllers side by side.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..codegen.writer import write_package
from ..controllers import DEFAULT, PAPER
from ..pipeline import generate
from ..resources import robots_dir
from ..runtime.cases import reference
from ..runtime.package import load_package
from ..runtime.simulate import SimulationDiverged, simulate
from .generate import stage_printer
from .simulate import write_simulation

RUNS = (("regulation", 20.0), ("tracking", 20.0), ("tracking", 60.0))
COLUMNS = ("final_error", "itae", "rms_error", "max_abs_torque", "max_deflection", "stage_switches")


def run(out: Path, quiet: bool = False) -> list[dict]:
    description = robots_dir() / "single_link.toml"
    if not quiet:
        print(f"generating {description.name}", file=sys.stderr)
    package = generate(description, stage_printer(quiet))
    target = write_package(package.files, out / "generated" / package.name, package.robot.source, force=True)
    pkg = load_package(target)
    rows = []
    for case, t_end in RUNS:
        for controller in PAPER:
            try:
                res = simulate(pkg, reference(case, 1, t_end), controller=controller, t_end=t_end, progress=False)
            except SimulationDiverged as exc:
                res = exc.result
            if controller == DEFAULT and t_end == 20.0:
                write_simulation(res, case, out / case)
            rows.append(res.metrics | {"case": case, "t_end": t_end, "controller": controller})
    return rows


def table(rows: list[dict]) -> str:
    header = "| case | t_end [s] | controller | " + " | ".join(COLUMNS) + " | diverged |"
    lines = [header, "|" + "---|" * (len(COLUMNS) + 4)]
    for r in rows:
        cells = [f"{r[c]:.3g}" if isinstance(r.get(c), float) else str(r.get(c, "")) for c in COLUMNS]
        lines.append(f"| {r['case']} | {r['t_end']:g} | {r['controller']} | " + " | ".join(cells)
                     + f" | {r['diverged']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = run(out, args.quiet)
    text = table(rows)
    (out / "metrics.md").write_text(text)
    (out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(text)
    print(f"figures: {out}/regulation/fig1_*.png, {out}/tracking/fig2_*.png; table: {out}/metrics.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
