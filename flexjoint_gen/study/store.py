"""Study: the results table on disk: one Parquet part per finished batch, combined at the end.

`<out>/parts/part-*.parquet` is written atomically one file per finished task,
`<out>/results.parquet` sorted by sample index at the end; `<out>/sweep.json`
records what the rows were computed from, so a rerun resumes and a different
sweep never mixes in.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import OutputError
from ..toolchain import write_atomically, write_text_atomically
from .spec import SweepSpec

PART_GLOB = "part-*.parquet"


def claim_output(out: Path, spec: SweepSpec, pkg) -> None:
    """sweep.json records what the folder's rows were computed from; a different sweep may not mix in."""
    manifest = {"robot": pkg.NAME, "package": package_digest(pkg), "controller": pkg.MODEL["controller"]["table"],
                "spec": spec.to_dict()}
    path = out / "sweep.json"
    (out / "parts").mkdir(parents=True, exist_ok=True)
    if path.exists():
        try:
            previous = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            previous = None
        if previous != manifest:
            raise OutputError([(f"{out}: holds the results of another sweep (spec, robot or its generated "
                                f"package differ from {path.name}); choose another -o or delete that folder")])
        return
    write_text_atomically(path, json.dumps(manifest, indent=2) + "\n")


def package_digest(pkg) -> str:
    return hashlib.sha256((Path(pkg.__file__).parent / "MANIFEST.json").read_bytes()).hexdigest()[:16]


def finished_samples(out: Path) -> set[int]:
    """Sample indices already in readable part files (a part is whole or absent: `write_atomically`)."""
    done: set[int] = set()
    for part in sorted((out / "parts").glob(PART_GLOB)):
        try:
            done.update(pq.ParquetFile(part).read(columns=["sample"]).column("sample").to_pylist())
        except (OSError, pa.ArrowException):
            print(f"note: {part} is unreadable; its samples are simulated again", file=sys.stderr)
    return done


def _as_schema(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """`table`'s columns in `schema`'s order and types, nulls for those it lacks (as it is when it has the
    schema already: a cast imports pyarrow.compute)."""
    if table.schema.equals(schema):
        return table
    columns = [table.column(f.name).cast(f.type) if f.name in table.column_names else pa.nulls(table.num_rows, f.type)
               for f in schema]
    return pa.Table.from_arrays(columns, schema=schema)


def write_part(out: Path, rows: list[dict], schema: pa.Schema) -> Path:
    table = pa.Table.from_pylist(rows, schema=schema)
    path = out / "parts" / f"part-{min(r['sample'] for r in rows):07d}.parquet"
    write_atomically(path, lambda tmp: pq.write_table(table, tmp))
    return path


def combine_parts(out: Path, schema: pa.Schema) -> pa.Table:
    """Every part's rows, one per sample, sorted by sample index; written to results.parquet.

    Parts are read by `pq.ParquetFile`, not `pq.read_table`: the latter imports pyarrow.dataset, a tenth of a
    second of a small sweep's wall time, for nothing a single file needs; and parts that come in sample order
    (the usual sweep: one batch of consecutive samples each) are not sorted again (pyarrow.compute, another
    0.04 s).  A part without one of the schema's columns (written by a version that had no such column) gets
    it as nulls; an unreadable one is skipped."""
    tables = []
    for part in sorted((out / "parts").glob(PART_GLOB)):
        try:
            tables.append(_as_schema(pq.ParquetFile(part).read(), schema))
        except (OSError, ValueError, pa.ArrowException):  # (pyarrow's errors are ValueErrors, some not its own)
            print(f"note: {part} is unreadable; its samples are left out", file=sys.stderr)
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    samples = table.column("sample").to_numpy()
    if np.any(np.diff(samples) <= 0):  # out of order, or a sample twice (a resumed sweep's overlapping parts)
        table = table.sort_by("sample")
        _, first = np.unique(table.column("sample").to_numpy(), return_index=True)
        table = table.take(pa.array(first))
    write_atomically(out / "results.parquet", lambda tmp: pq.write_table(table, tmp))
    return table
