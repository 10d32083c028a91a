"""The native models' functions as C over many cases at once: the ensemble co-simulation's kernels.

The native FMUs' C evaluates one case: CasADi generates it from the functions that
:mod:`fmu_src.native.models` traces from the project's Python. The kernels here evaluate the very
same functions (the same CasADi instructions, in the same order, on the same doubles) for many
cases at once: each instruction becomes a loop over a block of :data:`BLOCK` cases, which the
compiler turns into vector instructions, and blocks run on OpenMP threads. So a case of an
ensemble takes, operation for operation, the native FMU's arithmetic (no fast-math, no fused
multiply-add: ``-ffp-contract=off``), and the ensemble (:mod:`pupu3.cosim.ensemble`) needs no
second copy of any physics.

A kernel ``name(n, threads, arg, res)`` takes each argument and result as its nonzeros times
``n`` lanes (lane-contiguous rows: value ``j`` of lane ``c`` at ``j * n + c``), ``n`` a multiple of
:data:`BLOCK`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

BLOCK = 8
"""Cases per block: one AVX-512 vector (two AVX2 ones) of doubles, so a block's work values stay
in the first-level cache."""

_UNARY = {ca.OP_ASSIGN: "{0}", ca.OP_NEG: "(-{0})", ca.OP_EXP: "exp({0})", ca.OP_LOG: "log({0})",
          ca.OP_SQRT: "sqrt({0})", ca.OP_SQ: "({0}*{0})", ca.OP_TWICE: "(2.*{0})", ca.OP_SIN: "sin({0})",
          ca.OP_COS: "cos({0})", ca.OP_TAN: "tan({0})", ca.OP_ASIN: "asin({0})", ca.OP_ACOS: "acos({0})",
          ca.OP_ATAN: "atan({0})", ca.OP_NOT: "(!{0})", ca.OP_FLOOR: "floor({0})", ca.OP_CEIL: "ceil({0})",
          ca.OP_FABS: "fabs({0})", ca.OP_SIGN: "({0}<0?-1.:{0}>0?1.:{0})", ca.OP_ERF: "erf({0})",
          ca.OP_INV: "(1./{0})", ca.OP_SINH: "sinh({0})", ca.OP_COSH: "cosh({0})", ca.OP_TANH: "tanh({0})",
          ca.OP_ASINH: "asinh({0})", ca.OP_ACOSH: "acosh({0})", ca.OP_ATANH: "atanh({0})",
          ca.OP_LOG1P: "log1p({0})", ca.OP_EXPM1: "expm1({0})"}
_BINARY = {ca.OP_ADD: "({0}+{1})", ca.OP_SUB: "({0}-{1})", ca.OP_MUL: "({0}*{1})", ca.OP_DIV: "({0}/{1})",
           ca.OP_POW: "pow({0},{1})", ca.OP_CONSTPOW: "pow({0},{1})", ca.OP_LT: "({0}<{1})",
           ca.OP_LE: "({0}<={1})", ca.OP_EQ: "({0}=={1})", ca.OP_NE: "({0}!={1})", ca.OP_AND: "({0}&&{1})",
           ca.OP_OR: "({0}||{1})", ca.OP_FMOD: "fmod({0},{1})", ca.OP_COPYSIGN: "copysign({0},{1})",
           ca.OP_IF_ELSE_ZERO: "({0}?{1}:0.)", ca.OP_FMIN: "fmin({0},{1})", ca.OP_FMAX: "fmax({0},{1})",
           ca.OP_ATAN2: "atan2({0},{1})", ca.OP_HYPOT: "hypot({0},{1})"}
"""CasADi's scalar operations as C (casadi/core/calculus.hpp's printing of each, for doubles)."""

FLAGS = ("-O2", "-fopenmp", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared")
"""The kernels' compiler flags: vector instructions of this machine, IEEE arithmetic as the
FMUs' (no contraction into fused multiply-adds; -fno-math-errno only lets sqrt be a vector
instruction, the same correctly rounded result)."""


class KernelBuildError(RuntimeError):
    """The kernels could not be compiled here (no compiler, or it failed)."""


def kernel_source(function: ca.Function, name: str) -> str:
    """The C of ``function`` over blocks of cases (see the module's docstring)."""
    lines = []
    work = 1
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        inputs, outputs = function.instruction_input(k), function.instruction_output(k)
        if op == ca.OP_INPUT:
            i, nz = inputs
            work = max(work, outputs[0] + 1)
            lines.append(f"L w[{outputs[0]}][c] = arg[{i}][{nz} * n + b + c];")
        elif op == ca.OP_OUTPUT:
            o, nz = outputs
            lines.append(f"L res[{o}][{nz} * n + b + c] = w[{inputs[0]}][c];")
        elif op == ca.OP_CONST:
            work = max(work, outputs[0] + 1)
            lines.append(f"L w[{outputs[0]}][c] = {_c_double(function.instruction_constant(k))};")
        elif op in _UNARY or op in _BINARY:
            operands = [f"w[{i}][c]" for i in inputs]
            pattern = _UNARY[op] if len(operands) == 1 else _BINARY[op]
            work = max(work, outputs[0] + 1, *(i + 1 for i in inputs))
            lines.append(f"L w[{outputs[0]}][c] = {pattern.format(*operands)};")
        else:
            raise ValueError(f"{name}: CasADi operation {op} has no vector C here")
    body = "\n        ".join(lines)
    return f"""
void {name}(int n, int threads, const double *const *arg, double *const *res)
{{
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int b = 0; b < n; b += B) {{
        double w[{work}][B];
        {body}
    }}
}}
"""


def _c_double(value: float) -> str:
    value = float(value)
    if value != value:
        return "NAN"
    if value in (float("inf"), float("-inf")):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    return repr(value)


def lane_source(function: ca.Function, name: str) -> str:
    """The C of ``function`` case by case: CasADi's own C of it (the native FMUs'), called for each
    lane with its values gathered and its results scattered. For a function too large to
    compile as blocks (the drive's sub-step) that few lanes need at a time."""
    scalar = f"{name}_one"
    generator = ca.CodeGenerator(f"{scalar}.c", {"with_header": False, "casadi_real": "double",
                                                 "casadi_int": "long long int", "prefix": f"{scalar}_"})
    symbols = function.sx_in()
    generator.add(ca.Function(scalar, symbols, function.call(symbols)))
    generated = generator.dump()
    sizes_in = [function.nnz_in(i) for i in range(function.n_in())]
    sizes_out = [function.nnz_out(i) for i in range(function.n_out())]
    gather = "".join(f"            for (int j = 0; j < {size}; ++j) in{i}[j] = arg[{i}][j * n + c];\n"
                     for i, size in enumerate(sizes_in))
    scatter = "".join(f"            for (int j = 0; j < {size}; ++j) res[{o}][j * n + c] = out{o}[j];\n"
                      for o, size in enumerate(sizes_out))
    buffers = "".join(f"            double in{i}[{max(size, 1)}];\n" for i, size in enumerate(sizes_in))
    buffers += "".join(f"            double out{o}[{max(size, 1)}];\n" for o, size in enumerate(sizes_out))
    pointers_in = ", ".join(f"in{i}" for i in range(len(sizes_in)))
    pointers_out = ", ".join(f"out{o}" for o in range(len(sizes_out)))
    return f"""
{generated}
void {name}(int n, int threads, const double *const *arg, double *const *res)
{{
#pragma omp parallel num_threads(threads)
    {{
        const double *args[{max(function.sz_arg(), 1)}];
        double *results[{max(function.sz_res(), 1)}];
        long long int iw[{max(function.sz_iw(), 1)}];
        double w[{max(function.sz_w(), 1)}];
#pragma omp for schedule(static)
        for (int c = 0; c < n; ++c) {{
{buffers}            const double *ins[] = {{{pointers_in}}};
            double *outs[] = {{{pointers_out}}};
{gather}            for (int i = 0; i < {len(sizes_in)}; ++i) args[i] = ins[i];
            for (int o = 0; o < {len(sizes_out)}; ++o) results[o] = outs[o];
            {scalar}(args, results, iw, w, 0);
{scatter}        }}
    }}
}}
"""


_HEAD = ("/* generated by fmu_src/native/vector.py from the native models' CasADi functions */\n"
         "#include <math.h>\n"
         f"#define B {BLOCK}\n#define L for (int c = 0; c < B; ++c)\n")


def library_sources(functions: dict[str, ca.Function], lanes: dict[str, ca.Function] | None = None) -> dict[str, str]:
    """A C file per kernel, by name: ``functions`` as blocks of lanes, ``lanes`` lane by lane
    (:func:`lane_source`); each compiles on its own (in parallel)."""
    sources = {name: _HEAD + kernel_source(function, name) for name, function in functions.items()}
    sources.update({name: _HEAD + lane_source(function, name) for name, function in (lanes or {}).items()})
    return sources


def _compiler() -> str | None:
    from .build import compiler, host_platform

    platform = host_platform()
    return compiler(platform) if platform == "linux64" else None


def kernels_available() -> bool:
    """Whether this machine can build the kernels (Linux with a C compiler)."""
    return _compiler() is not None


class Kernels:
    """A compiled kernel library; ``call(name, *arrays)`` evaluates a function over the lanes."""

    def __init__(self, path: Path, functions: dict[str, ca.Function], lanes: frozenset[str] = frozenset()):
        self._library = ctypes.CDLL(str(path))
        self._lanes = lanes
        self._shapes = {name: ([f.nnz_in(i) for i in range(f.n_in())], [f.nnz_out(i) for i in range(f.n_out())])
                        for name, f in functions.items()}
        self._entries = {}
        for name in functions:
            entry = getattr(self._library, name)
            entry.restype = None
            entry.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                              ctypes.POINTER(ctypes.c_void_p)]
            self._entries[name] = entry
        self.threads = 1

    def call(self, name: str, *arguments: np.ndarray, threads: int | None = None) -> list[np.ndarray]:
        """``name``'s results for ``arguments``, each a C-contiguous float64 array (nonzeros, n),
        on ``threads`` OpenMP threads (default :attr:`threads`)."""
        sizes_in, sizes_out = self._shapes[name]
        n = arguments[0].shape[-1]
        if n % BLOCK and name not in self._lanes:
            raise ValueError(f"{name}: {n} lanes is not a multiple of {BLOCK}")
        for size, array in zip(sizes_in, arguments, strict=True):
            if array.shape != (size, n) or array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError(f"{name}: an argument must be a C-contiguous ({size}, {n}) float64 array")
        results = [np.zeros((size, n)) for size in sizes_out]
        arg = (ctypes.c_void_p * len(arguments))(*(a.ctypes.data for a in arguments))
        res = (ctypes.c_void_p * max(len(results), 1))(*(r.ctypes.data for r in results))
        self._entries[name](n, self.threads if threads is None else threads, arg, res)
        return results


def kernel_folder() -> Path:
    """Where compiled kernels are kept: ``$PUPU3_KERNEL_DIR``, else pupu3's cache folder's
    ``ensemble`` (``pupu3.fmu_cache.cache_root``), else the temporary folder's."""
    if os.environ.get("PUPU3_KERNEL_DIR"):
        return Path(os.environ["PUPU3_KERNEL_DIR"])
    from pupu3.fmu_cache import cache_root

    root = cache_root()
    return (root / "ensemble") if root is not None else Path(tempfile.gettempdir()) / "pupu3-ensemble"


def build_kernels(functions: dict[str, ca.Function], folder: Path | None = None,
                  lanes: dict[str, ca.Function] | None = None) -> Kernels:
    """Compile ``functions`` (as blocks) and ``lanes`` (lane by lane) into a kernel library (once
    per source: kept in ``folder``, default :func:`kernel_folder`, under the sources' digest;
    a process that finds another building it waits for it) and load it."""
    import fcntl

    lanes = lanes or {}
    sources = library_sources(functions, lanes)
    cc = _compiler()
    if cc is None:
        raise KernelBuildError("the ensemble's kernels need a C compiler on Linux (gcc)")
    march = "-march=native"
    digest = hashlib.sha256("\n".join((*sources.values(), cc, march, *FLAGS)).encode()).hexdigest()[:20]
    folder = Path(folder) if folder is not None else kernel_folder()
    path = folder / f"kernels-{digest}.so"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / f"kernels-{digest}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # one build; the others wait for it and load it
            if not path.exists():
                _compile(cc, [march, *FLAGS], sources, path)
        return Kernels(path, {**functions, **lanes}, frozenset(lanes))
    except OSError as error:  # an unwritable cache folder, a library that does not load
        raise KernelBuildError(f"the ensemble's kernels cannot be kept in {folder}: {error}") from None


def _compile(cc: str, flags: list[str], sources: dict[str, str], path: Path) -> None:
    """Each source to an object, two compilers at a time, then one shared library at ``path``
    (renamed into place whole)."""
    with tempfile.TemporaryDirectory(dir=path.parent) as scratch:
        objects, running = [], []
        try:
            for name, text in sources.items():
                c_file = Path(scratch) / f"{name}.c"
                c_file.write_text(text)
                objects.append(str(c_file.with_suffix(".o")))
                running.append(subprocess.Popen([cc, *flags, "-c", "-o", objects[-1], str(c_file)],
                                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
                if len(running) >= 2:
                    _finished(running.pop(0))
            while running:
                _finished(running.pop(0))
            built = Path(scratch) / "kernels.so"
            _finished(subprocess.Popen([cc, *flags, "-o", str(built), *objects, "-lm"], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.PIPE, text=True))
        except OSError as error:
            raise KernelBuildError(f"the ensemble's kernels could not be compiled: {error}") from None
        finally:
            for process in running:
                process.kill()
        os.replace(built, path)


def _finished(process: subprocess.Popen) -> None:
    try:
        _, stderr = process.communicate(timeout=900)
    except subprocess.TimeoutExpired:
        process.kill()
        raise KernelBuildError("the ensemble's kernels could not be compiled: the compiler took over 15 min") from None
    if process.returncode != 0:
        raise KernelBuildError(f"the ensemble's kernels could not be compiled: {stderr.strip()[-300:]}")
