"""Stage 4 (codegen): the call form of the package's Functions as C, each shared sub-Function compiled once.

`call_form_sources(functions, stem)` runs ONE casadi.CodeGenerator over every Function, so each
sub-Function the laws call (`<robot>_regressor`, `<robot>_torque`, ... and the forward-derivative
Functions CasADi makes of them, `fwd1_...`) is printed once, as `static int casadi_f<k>(...)`.  That
file is then cut into translation units that `make -j2` compiles in parallel:

* `<fn>.c` per Function of the dict: its body (`casadi_f<k>`, static) and its CasADi C API
  (`<fn>`, `<fn>_work`, ...), exactly as a CodeGenerator of that Function alone would write them,
  except that the sub-Functions it calls are not copied in: they are declared and called;
* `<sub>.c` per sub-Function that is not itself in the dict: its body alone, as the global
  symbol `<sub>` (`int <sub>(const casadi_real** arg, casadi_real** res, casadi_int* iw,
  casadi_real* w, int mem)`), e.g. `fwd1_fwd1_panda_regressor.c`.  A sub-Function that is also in
  the dict (`<robot>_regressor`) is called through its API symbol `<fn>`;
* `<fn>.h` per Function of the dict, as CasADi writes it for that Function.

A caller passes its own work arrays on (CasADi sizes `<fn>_SZ_W` etc. for the calls), so the split
changes no result.  Every unit keeps CasADi's preamble with its own prefix (`<unit>_`) for the
internal symbols (sparsity patterns, `casadi_sq`, ...), so the objects link into one library.
Anything in CasADi's output this module does not recognise is an error, not a guess.
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

ALL = "flexjoint_all"  # the one CodeGenerator's file name (also its symbol prefix, `flexjoint_all_`)
_BODY = re.compile(r"^(static )?int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
                   r"casadi_int\* iw, casadi_real\* w, int mem\) \{$")
_NAME = re.compile(r"^/\* (\w+):\(.*\*/$")
_SPARSITY = re.compile(r"^static const casadi_int (casadi_s\d+)\[")
_CONSTANT = re.compile(r"^static const casadi_real (casadi_\w+)\[\d+\] = ?$")  # casadi_zeros of an MX body
_EXPORT = re.compile(r"^CASADI_SYMBOL_EXPORT [^(]*?\b(\w+)\(")
_AUX = re.compile(r"^[\w ]*?\*?\b(casadi_\w+)\(")
_PREFIXED = re.compile(r"^#define (casadi_\w+) CASADI_PREFIX\(\w+\)$")
_SYMBOL = re.compile(r"\bcasadi_\w+\b")
_LITERAL = re.compile(r'"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'|/\*.*?\*/')
_EXTERN_C = ('extern "C" {', '} /* extern "C" */')
PROTOTYPE = "int {}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);"


class CasadiOutputError(RuntimeError):
    """CasADi's generated C is not laid out as this module expects (another CasADi version?)."""


@dataclass
class _Parsed:
    """The one CodeGenerator's C, in top-level items."""

    head: list[str]  # up to the internal-symbol defines, CASADI_PREFIX included
    prefixed: list[str]  # `#define casadi_x CASADI_PREFIX(x)` lines
    visibility: list[str]  # the CASADI_SYMBOL_EXPORT block and any other common preprocessor items
    aux: dict[str, list[str]] = field(default_factory=dict)  # casadi_sq, ... -> definition
    version: list[str] = field(default_factory=list)
    sparsity: dict[str, str] = field(default_factory=dict)  # casadi_s<k> -> its line
    bodies: dict[str, tuple[str, list[str]]] = field(default_factory=dict)  # casadi_f<k> -> (Function name, lines)
    api: dict[str, list[list[str]]] = field(default_factory=dict)  # public name -> its API items
    trailer: list[str] = field(default_factory=list)


def call_form_sources(functions: dict[str, ca.Function], reserved: set[str] = frozenset()) -> dict[str, str]:
    """`{file name: text}`: `<fn>.c`/`<fn>.h` per Function and `<sub>.c` per shared sub-Function.

    `reserved`: file stems the caller writes itself (a sub-Function's unit avoids them)."""
    cg = ca.CodeGenerator(f"{ALL}.c", {"with_header": True})
    for f in functions.values():
        cg.add(f)
    with tempfile.TemporaryDirectory(prefix="flexjoint_c_") as tmp:
        cg.generate(tmp + os.sep)  # a prefix, not a chdir: nothing is written in the cwd
        source, header = ((Path(tmp) / f"{ALL}.{ext}").read_text(encoding="utf-8").replace("\r\n", "\n")
                          .replace(tmp + os.sep, "").replace(tmp, "") for ext in ("c", "h"))
    sizes = {name: (f.n_in(), f.n_out(), f.sz_arg(), f.sz_res()) for name, f in functions.items()}
    return split(source, header, sizes, reserved)


def split(source: str, header: str, sizes: dict[str, tuple[int, int, int, int]],
          reserved: set[str] = frozenset()) -> dict[str, str]:
    """Cut one CodeGenerator's `source`/`header` into units (module docstring).

    `sizes`: per Function of the dict (in the order added), its (n_in, n_out, sz_arg, sz_res)."""
    public = list(sizes)
    parsed = _parse(source, public)
    for name, (n_in, n_out, sz_arg, sz_res) in sizes.items():
        if sz_arg > n_in or sz_res > n_out:
            parsed.api[name] = [_own_pointers(item, n_in, n_out, sz_arg, sz_res) if _EXPORT.match(item[0]).group(1)
                                == name else item for item in parsed.api[name]]
    wrapped = {}  # casadi_f<k> -> the public name whose API calls it
    for name in public:
        calls = [s for s in _uses([line for item in parsed.api[name] for line in item]) if s in parsed.bodies]
        if len(set(calls)) != 1:
            raise CasadiOutputError(f"CasADi C: the API of {name} calls {sorted(set(calls))}, expected one body")
        wrapped.setdefault(calls[0], name)
    # every body is one unit's: its public Function's, else its own (a sub-Function only the laws call)
    unit_of, symbol_of, taken = {}, {}, set(public) | set(reserved)
    for k, name in wrapped.items():
        unit_of[k], symbol_of[k] = name, name
    for k, (name, _) in parsed.bodies.items():
        if k not in unit_of:
            stem, j = name, 1  # not a public name, nor one of a public Function's API symbols (<fn>_work, ...)
            while stem in taken or any(stem.startswith(f"{p}_") for p in public):
                stem, j = f"unit{j}_{name}", j + 1
            taken.add(stem)
            unit_of[k], symbol_of[k] = stem, stem
    units: dict[str, str] = {}
    for k in parsed.bodies:
        unit = unit_of[k]
        units[f"{unit}.c"] = _unit_source(parsed, unit, k, symbol_of, unit in public)
    for name, text in _split_header(header, public).items():
        units[f"{name}.h"] = text
    return units


# ------------------------------------------------------------- parsing


def _strip(line: str) -> str:
    return _LITERAL.sub('""', line)


def _items(lines: list[str]) -> list[list[str]]:
    """Top-level items: runs of lines separated by blank lines outside any braces."""
    items, current, depth = [], [], 0
    for line in lines:
        if not line.strip() and depth == 0:
            if current:
                items.append(current)
            current = []
            continue
        current.append(line)
        if ("{" in line or "}" in line) and line.strip() not in _EXTERN_C:
            stripped = _strip(line) if '"' in line or "'" in line or "/*" in line else line
            depth += stripped.count("{") - stripped.count("}")
            if depth < 0:
                raise CasadiOutputError(f"CasADi C: unbalanced braces at {line!r}")
    if current:
        items.append(current)
    return items


def _parse(source: str, public: list[str]) -> _Parsed:
    items = _items(source.split("\n"))
    try:
        cut = next(i for i, item in enumerate(items) if item[0] == "/* Add prefix to internal symbols */")
    except StopIteration:
        raise CasadiOutputError("CasADi C: no '/* Add prefix to internal symbols */' block") from None
    head = [line for item in items[:cut] for line in [*item, ""]]
    if not any(line.startswith("  #define CASADI_PREFIX(ID) ") for line in head):
        raise CasadiOutputError("CasADi C: no default CASADI_PREFIX definition")
    prefixed = items[cut][1:]
    if not all(_PREFIXED.match(line) for line in prefixed):
        raise CasadiOutputError("CasADi C: unexpected line among the internal-symbol defines")
    parsed = _Parsed(head, prefixed, [])
    api_names = sorted(public, key=len, reverse=True)
    for item in items[cut + 1:]:
        first = item[0]
        body = next((m for m in map(_BODY.match, item[:2]) if m), None)
        if body is not None:
            named = _NAME.match(first)
            if named is None or item[-1] != "}":
                raise CasadiOutputError(f"CasADi C: function {body.group(2)} without its '/* name:(...) */' line")
            parsed.bodies[body.group(2)] = (named.group(1), item)
        elif first == "/* Configuration this file was compiled with */":
            parsed.version = item
        elif _SPARSITY.match(first):
            _parse_sparsity(item, parsed.sparsity)
        elif _CONSTANT.match(first):
            parsed.aux[_CONSTANT.match(first).group(1)] = item
        elif _EXPORT.match(first):
            ident = _EXPORT.match(first).group(1)
            owner = next((p for p in api_names if ident == p or ident.startswith(f"{p}_")), None)
            if owner is None:
                raise CasadiOutputError(f"CasADi C: exported {ident} belongs to no Function")
            parsed.api.setdefault(owner, []).append(item)
        elif item == ["#ifdef __cplusplus", '} /* extern "C" */', "#endif"]:
            parsed.trailer = item
        elif all(line.startswith(("#", " ", "/*")) for line in item):
            parsed.visibility.append(item)
        elif _AUX.match(first) and not re.fullmatch(r"casadi_f\d+\w*", _AUX.match(first).group(1)):
            parsed.aux[_AUX.match(first).group(1)] = item
        else:
            raise CasadiOutputError(f"CasADi C: unexpected top-level item {first!r}")
    missing = [p for p in public if p not in parsed.api]
    if missing or not parsed.trailer or not parsed.version:
        raise CasadiOutputError(f"CasADi C: incomplete output (API of {missing}, trailer, version block)")
    return parsed


def _parse_sparsity(item: list[str], sparsity: dict[str, str]) -> None:
    """`static const casadi_int casadi_s<k>[m] = {...};` items: one line each, or a long pattern continued."""
    current = None
    for line in item:
        m = _SPARSITY.match(line)
        if m is not None and current is None:
            current = m.group(1)
            sparsity[current] = line
        elif current is not None and m is None:
            sparsity[current] += "\n" + line
        else:
            raise CasadiOutputError(f"CasADi C: unexpected line among the sparsity patterns: {line!r}")
        if line.endswith("};"):
            current = None
    if current is not None:
        raise CasadiOutputError(f"CasADi C: sparsity pattern {current} without its end")


# ------------------------------------------------------------- units


def _own_pointers(wrapper: list[str], n_in: int, n_out: int, sz_arg: int, sz_res: int) -> list[str]:
    """The API function `<fn>` of a Function with calls: CasADi's calls use `arg` and `res` beyond n_in and
    n_out as scratch, so it copies the caller's pointers into arrays of its own (callers may pass n_in, n_out)."""
    call = re.fullmatch(r"  return (casadi_f\d+)\(arg, res, iw, w, mem\);", wrapper[1]) if len(wrapper) == 3 else None
    if call is None:
        raise CasadiOutputError(f"CasADi C: unexpected API function {wrapper[0]!r}")
    return [wrapper[0],
            "  /* the calls inside use arg and res beyond the inputs and outputs: the caller's need not */",
            f"  const casadi_real* a[{sz_arg}];", f"  casadi_real* r[{sz_res}];", "  casadi_int k;",
            f"  for (k = 0; k < {n_in}; ++k) a[k] = arg[k];", f"  for (k = 0; k < {n_out}; ++k) r[k] = res[k];",
            f"  return {call.group(1)}(a, r, iw, w, mem);", wrapper[2]]


def _uses(lines: list[str]) -> set[str]:
    return set(_SYMBOL.findall("\n".join(lines)))


def _unit_source(parsed: _Parsed, unit: str, k: str, symbol_of: dict[str, str], public: bool) -> str:
    """The translation unit `unit`: body `k`, and the API of `unit` if it is a Function of the dict."""
    name, body = parsed.bodies[k]
    api = [line for item in parsed.api[unit] for line in [*item, ""]] if public else []
    if not public:  # a sub-Function's unit: its body is the global symbol `unit`
        body = [body[0], body[1].replace("static int ", "int ", 1), *body[2:]]
    own = [*body, *api]
    used = _uses(own)
    aux = []  # helpers in CasADi's order, with the helpers they use
    for aux_name in reversed(list(parsed.aux)):
        if aux_name in used:
            used |= _uses(parsed.aux[aux_name])
    for aux_name, item in parsed.aux.items():
        if aux_name in used:
            aux += [*item, ""]
    called = sorted((s for s in used if s in parsed.bodies and s != k), key=lambda s: int(s[len("casadi_f"):]))
    defines = []
    for line in parsed.prefixed:
        symbol = _PREFIXED.match(line).group(1)
        if symbol in called or (symbol == k and not public):
            defines.append(f"#define {symbol} {symbol_of[symbol]}")
        elif symbol in used:
            defines.append(line)
    head = [re.sub(r"CASADI_PREFIX\(ID\) \w+ ## ID", f"CASADI_PREFIX(ID) {unit}_ ## ID", line) for line in parsed.head]
    version = [line.replace(f"{ALL}_", f"{unit}_") for line in parsed.version] + [""] if public else []
    sparsity = [parsed.sparsity[s] for s in parsed.sparsity if s in used]
    extern = []
    if called:
        extern = ["/* sub-Functions, compiled once in their own files */",
                  *(PROTOTYPE.format(s) + f"  /* {parsed.bodies[s][0]} */" for s in called), ""]
    lines = [*head, "/* Add prefix to internal symbols */", *defines, "",
             *[line for item in parsed.visibility for line in [*item, ""]], *aux, *version,
             *([*sparsity, ""] if sparsity else []), *extern, *own, "", *parsed.trailer]
    return "\n".join(lines) + "\n"


def _split_header(header: str, public: list[str]) -> dict[str, str]:
    """`<fn>.h` per Function: CasADi's preamble, the Function's declarations, its version functions, the end."""
    lines = header.split("\n")
    starts = {}
    for i, line in enumerate(lines):
        for name in public:
            if line.startswith(f"int {name}(const casadi_real** arg"):
                starts[name] = i
    version = [i for i, line in enumerate(lines) if line.startswith(f"void {ALL}_casadi_version(")]
    if len(starts) != len(public) or len(version) != 1 or lines[version[0] + 3] != "#ifdef __cplusplus":
        raise CasadiOutputError("CasADi header: not one declaration block per Function")
    order = sorted(starts.values())
    first, end = order[0], version[0]
    tail = lines[end:]
    texts = {}
    for name in public:
        start = starts[name]
        stop = next((i for i in order if i > start), end)
        block = lines[start:stop]
        texts[name] = "\n".join([*lines[:first], *block, *(t.replace(f"{ALL}_", f"{name}_") for t in tail)])
    return texts
