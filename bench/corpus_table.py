"""The README's corpus table: every vendor-URDF chain of tests/support/corpus.py against Pinocchio.

usage: PYTHONPATH=.:tests python bench/corpus_table.py     (about a minute)
Worst error over 20 seeded states of D, C q', G, Y P and the skew check, each relative to
max(1, max |Pinocchio|) as in tests/conftest.py assert_close.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from support.corpus import CHAINS, compare_chain

SEED = 20240601


def main() -> None:
    print("| robot file | chain (base -> tip) | joints | base params | warnings | worst error |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for chain in CHAINS:
            w = compare_chain(chain, Path(tmp), SEED)
            worst = max(w[k] for k in ("D", "Cv", "G", "YP", "skew"))
            where = f"{chain.package}/{chain.rel}" if chain.package else f"robots/{chain.rel}"
            print(f"| {where} | {chain.base} -> {chain.tip} | {w['n']} ({w['kinds']}) | {w['n_base']} | "
                  f"{w['warnings']} | {worst:.1e} |", flush=True)


if __name__ == "__main__":
    main()
