"""The project's one way to compile a kernel: ``numba.njit`` with the on-disk cache, fastmath off.

Every compiled function of the hexapod packages is decorated with :func:`njit` from
here, so they share one policy:

* ``cache=True``: compiled once, loaded from disk by every later process.
* ``fastmath=False``, ``error_model="numpy"``: IEEE results, identical between runs and
  with ``NUMBA_DISABLE_JIT=1`` (the interpreted path) up to libm round-off.
* The cache directory is ``__pycache__/numba`` beside this file (inside the workspace's
  ``install/``, whichever shell or ``ros2 run`` starts a node; ``$NUMBA_CACHE_DIR`` if a
  user sets it), plus a sub-directory named by a hash of every kernel module's source
  (:data:`KERNEL_MODULES`). Numba's own check looks only at the file that defines a
  function, so a caller cached in one module would otherwise keep a stale copy of a
  callee changed in another: with the hash a change to any kernel recompiles them all.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import pathlib

import numba

#: (package, module) of every module that defines compiled kernels; part of the cache key.
KERNEL_MODULES = (
    ("hexapod_kinematics", "jit"),
    ("hexapod_kinematics", "kernels"),
    ("hexapod_plant", "kernels"),
    ("hexapod_control", "kernels"),
)


def _module_file(package: str, module: str) -> pathlib.Path | None:
    """The source file of ``package.module`` without importing the package."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    for loc in spec.submodule_search_locations:
        f = pathlib.Path(loc) / f"{module}.py"
        if f.is_file():
            return f
    return None


def kernel_source_hash() -> str:
    """16 hex digits of SHA-256 over the kernel modules' sources (missing ones count as empty)."""
    h = hashlib.sha256()
    for package, module in KERNEL_MODULES:
        f = _module_file(package, module)
        h.update(f"{package}.{module}\0".encode())
        h.update(f.read_bytes() if f is not None else b"")
    return h.hexdigest()[:16]


def cache_dir() -> pathlib.Path:
    """Where the compiled kernels of this source are cached (see the module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or str(pathlib.Path(__file__).resolve().parent / "__pycache__" / "numba")
    return pathlib.Path(base) / kernel_source_hash()


CACHE_DIR = cache_dir()
# Read by numba when a cached function is decorated (its cache locator), not when compiling.
numba.config.CACHE_DIR = str(CACHE_DIR)

#: True when ``NUMBA_DISABLE_JIT=1``: the kernels run as plain Python.
JIT_DISABLED = bool(numba.config.DISABLE_JIT)


def njit(*args, **kwargs):
    """``numba.njit`` with the project's policy (cache on, fastmath off); same call forms."""
    kwargs.setdefault("cache", True)
    kwargs.setdefault("fastmath", False)
    kwargs.setdefault("error_model", "numpy")
    kwargs.setdefault("nogil", True)
    return numba.njit(*args, **kwargs)


def compiled_signatures() -> dict[str, int]:
    """How many type signatures each kernel of the imported :data:`KERNEL_MODULES` has compiled
    or loaded (``{"package.module.function": n}``); a count that grows during a run means a
    kernel was compiled inside it."""
    import sys

    out = {}
    for package, module in KERNEL_MODULES:
        mod = sys.modules.get(f"{package}.{module}")
        if mod is None:
            continue
        for name, obj in vars(mod).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                out[f"{package}.{module}.{name}"] = len(obj.signatures)
    return out
