"""Stage 4 (codegen): CasADi Functions -> the files of a generated package, and writing them.

    python_source.py   SX Function -> Python source that rebuilds it (the package's functions.py)
    loops.py           a builder's repeated blocks -> for loops (the same operations, in the same order)
    package_files.py   templates/ -> __init__.py, functions.py, README.md; model.json, MANIFEST.json
    c_export.py        the optional c/ directory (CasADi C, Makefile, README)
    writer.py          files -> generated/<robot>/, atomically, never over a foreign package
"""
