"""CasADi functions compiled to C once and cached on disk, for solvers that call them thousands of times.

CasADi evaluates an ``SX`` function on its virtual machine, one instruction at
a time.  MPC's FATROP calls its NLP's functions (objective, constraints,
gradient, Jacobian, Lagrangian Hessian) several times per iteration, tens of
thousands of times a day; the same functions generated as C and compiled
take less of MPC's time per day, with bit-identical plans.

Compiling a K=48 problem takes about 14 s (:data:`FLAGS`), so the shared
library is kept in the project's cache (:func:`lbcx.inputs.fetch.cache_dir`
``/compiled``) under a name that hashes
the generated source, the compiler and its flags: a changed model, horizon or
option compiles anew, everything else loads in milliseconds.  The library is
written under a temporary name and renamed into place, so parallel runs
compiling the same problem never load a half-written file.

Without a working C compiler (``$CC``, else ``cc``) the functions stay on the
virtual machine, with one warning: same results, slower.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

log = logging.getLogger(__name__)

#: Compiler flags: -O1 compiles in half the time of -O2, and its code runs as fast.
FLAGS: tuple[str, ...] = ("-O1", "-fPIC", "-shared")


def compiler() -> list[str] | None:
    """The C compiler command (``$CC`` or ``cc``), or ``None`` if there is none on the path."""
    cmd = shlex.split(os.environ.get("CC", "cc"))
    return cmd if cmd and shutil.which(cmd[0]) else None


def library_dir() -> Path:
    from lbcx.inputs.fetch import cache_dir  # the data package imports pandas/pooch: only when compiling

    path = cache_dir() / "compiled"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compile_functions(functions: dict[str, ca.Function], name: str) -> dict[str, ca.Function]:
    """The same functions, by name, evaluated by compiled C code (or ``functions`` unchanged, with a warning).

    ``name`` prefixes the library's file name (readable cache listings); the
    hash of the source decides whether it is reused.
    """
    cc = compiler()
    if cc is None:
        log.warning("no C compiler (set CC): %s's CasADi functions run on CasADi's virtual machine "
                    "(same results, slower; docs/decisions.md)", name)
        return functions
    gen = ca.CodeGenerator("lbcx_nlp.c", {"with_header": False})  # the name must be a C identifier
    for fname in sorted(functions):
        gen.add(functions[fname])
    source = gen.dump()
    key = hashlib.sha256("\n".join([ca.__version__, shlex.join(cc), *FLAGS, source]).encode()).hexdigest()[:16]
    lib = Path(f"{name}-{key}.so")
    try:
        lib = library_dir() / lib.name
        if not lib.exists():
            _build(cc, source, lib)
    except (OSError, subprocess.CalledProcessError) as err:  # no writable cache, or the compiler failed
        detail = getattr(err, "stderr", "") or err
        log.warning("compiling %s failed (%s): its CasADi functions run on CasADi's virtual machine "
                    "(same results, slower; docs/decisions.md)", lib, str(detail).strip()[-500:])
        return functions
    return {fname: ca.external(fname, str(lib)) for fname in functions}


def _build(cc: list[str], source: str, lib: Path) -> None:
    """Compile ``source`` into ``lib`` atomically (temporary names in the same folder, then a rename)."""
    log.info("compiling %s (once; cached)", lib.name)
    with tempfile.TemporaryDirectory(dir=lib.parent, prefix=".build-") as tmp:
        src, out = Path(tmp) / "nlp.c", Path(tmp) / "nlp.so"
        src.write_text(source)
        subprocess.run([*cc, *FLAGS, str(src), "-o", str(out), "-lm"], check=True, capture_output=True, text=True)
        os.replace(out, lib)
