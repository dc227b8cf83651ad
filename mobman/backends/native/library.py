"""Compile mobman's C++ kernels (``kernels.cpp``) against Pinocchio's headers and cache the library.

The library is built once per source, compiler, flags, header version and CPU and kept in the user's cache
(``$MOBMAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/mobman``, else ``~/.cache/mobman``). It uses
Pinocchio's header-only templates and Eigen only; nothing links against Pinocchio's shared
libraries, so it does not depend on their ABI.

Headers are looked up in this order: ``$MOBMAN_PINOCCHIO_INCLUDE`` and ``$MOBMAN_EIGEN_INCLUDE``
(one directory each), then the ``include`` directory of the installed ``pin`` wheel (its
``cmeel.prefix``, which also holds Boost and, with the ``cmeel-eigen`` package, Eigen), then
``/usr/include`` and ``/opt/openrobots/include``. The compiler is ``$CXX``, else ``c++``/``g++``/
``clang++`` on the PATH.

Building takes about two minutes and up to 4 GB of memory on a 2-core machine; ``mobman native
build`` does it ahead of time (the set-up script runs it). Concurrent builds (parallel sweep
workers) wait on a file lock and the finished library is moved into place atomically.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pinocchio

from mobman.errors import BuildError

SOURCE = Path(__file__).with_name("kernels.cpp")
ABI_VERSION = 5  # mm_abi_version() of a library this Python code can drive

# what Pinocchio's own CMake export sets for its users (variant of 25 joint types needs the larger MPL limits)
_DEFINES = (
    "NDEBUG",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
)
# -march=native: tuned to this CPU (25 % faster than plain -O2 here); the CPU is part of the cache key
_FLAGS = ("-O3", "-march=native", "-std=c++17", "-fPIC", "-shared", "-fvisibility=hidden", "-w")
_loaded: dict[Path, ctypes.CDLL] = {}


@dataclass(frozen=True)
class Toolchain:
    """Where the compiler and the headers are.

    Attributes:
        compiler: path of the C++ compiler.
        include_dirs: header directories (Pinocchio, Boost, Eigen).
        version: the compiler's ``--version`` first line.
    """

    compiler: str
    include_dirs: tuple[str, ...]
    version: str


def cache_dir() -> Path:
    """The directory that holds built libraries."""
    if os.environ.get("MOBMAN_CACHE_DIR"):
        return Path(os.environ["MOBMAN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mobman"


def _candidate_include_dirs() -> list[Path]:
    out = []
    for var in ("MOBMAN_PINOCCHIO_INCLUDE", "MOBMAN_EIGEN_INCLUDE"):
        if os.environ.get(var):
            out.append(Path(os.environ[var]))
    pkg = Path(pinocchio.__file__).resolve()
    for parent in pkg.parents:  # .../cmeel.prefix/lib/python3.X/site-packages/pinocchio/__init__.py
        if parent.name == "cmeel.prefix":
            out += [parent / "include", parent / "include" / "eigen3"]
            break
    out += [Path("/usr/include"), Path("/usr/include/eigen3"), Path("/opt/openrobots/include")]
    return out


def find_toolchain() -> Toolchain:
    """The compiler and header directories, or a :class:`BuildError` naming what is missing."""
    compiler = os.environ.get("CXX") or next(
        (p for p in (shutil.which(c) for c in ("c++", "g++", "clang++")) if p), None
    )
    if not compiler:
        raise BuildError("no C++ compiler found (set CXX or install g++); mobman falls back to Python")
    found: dict[str, Path] = {}
    for d in _candidate_include_dirs():
        for key, marker in (
            ("pinocchio", "pinocchio/multibody.hpp"),
            ("boost", "boost/variant.hpp"),
            ("eigen", "Eigen/Core"),
        ):
            if key not in found and (d / marker).is_file():
                found[key] = d
    missing = [k for k in ("pinocchio", "boost", "eigen") if k not in found]
    if missing:
        hint = " (pip install cmeel-eigen)" if "eigen" in missing else ""
        raise BuildError(
            f"headers not found: {', '.join(missing)}{hint}; searched {[str(d) for d in _candidate_include_dirs()]}"
        )
    try:
        version = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"the C++ compiler {compiler} does not run: {exc}") from None
    dirs = tuple(dict.fromkeys(str(found[k]) for k in ("pinocchio", "boost", "eigen")))
    return Toolchain(compiler=compiler, include_dirs=dirs, version=version.splitlines()[0] if version else "")


def _header_stamp(include_dirs: tuple[str, ...]) -> str:
    """Versions of the headers that go into the build (a change rebuilds)."""
    parts = []
    for d in include_dirs:
        for rel in ("pinocchio/config.hpp", "Eigen/src/Core/util/Macros.h", "boost/version.hpp"):
            f = Path(d) / rel
            if f.is_file():
                parts.append(f"{rel}:{hashlib.sha256(f.read_bytes()).hexdigest()[:16]}")
    return ";".join(parts)


def _cpu_model() -> str:
    """The CPU the library is tuned for (``-march=native``)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    first_cpu = [ln for ln in lines if ln.startswith(("model name", "flags"))][:2]
    return "\n".join(first_cpu) or platform.machine() + " " + platform.processor()


def library_path(toolchain: Toolchain | None = None) -> Path:
    """Where the library for this source, compiler, headers and CPU is (or would be) cached."""
    tc = toolchain or find_toolchain()
    parts = [SOURCE.read_text(), tc.compiler, tc.version, " ".join(_FLAGS + _DEFINES), _header_stamp(tc.include_dirs)]
    key = hashlib.sha256("\n".join([*parts, _cpu_model()]).encode()).hexdigest()[:16]
    return cache_dir() / f"mobman_native-{key}.so"


def build(*, force: bool = False, verbose: bool = True) -> Path:
    """Compile the kernels if they are not cached yet; return the library's path.

    Raises:
        BuildError: no compiler or headers, or the compiler failed (its output is in the message).
    """
    tc = find_toolchain()
    target = library_path(tc)
    if target.is_file() and not force:
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target.parent / "build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # a parallel worker may be building the same library
        if target.is_file() and not force:
            return target
        if verbose:
            print(f"mobman: compiling the native kernels with {tc.compiler} (once; about 2 min) ...", file=sys.stderr)
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
            out = Path(tmp) / target.name
            cmd = [tc.compiler, *_FLAGS, *(f"-D{d}" for d in _DEFINES)]
            cmd += [f"-I{d}" for d in tc.include_dirs] + [str(SOURCE), "-o", str(out)]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise BuildError(
                    f"compiling {SOURCE.name} failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}\ncommand: "
                    + " ".join(cmd)
                )
            os.replace(out, target)
        if verbose:
            print(f"mobman: native kernels built in {time.perf_counter() - start:.0f} s: {target}", file=sys.stderr)
    return target


def load(*, build_if_missing: bool = False) -> ctypes.CDLL:
    """The loaded library (built first if ``build_if_missing``).

    Raises:
        BuildError: not built (and not asked to build), cannot be built, or of another ABI version.
    """
    path = build(verbose=True) if build_if_missing else library_path()
    if path in _loaded:
        return _loaded[path]
    if not path.is_file():
        raise BuildError(f"the native kernels are not built yet ({path}); run `mobman native build`")
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise BuildError(f"cannot load {path}: {exc}") from None
    lib.mm_abi_version.restype = ctypes.c_int
    if lib.mm_abi_version() != ABI_VERSION:
        raise BuildError(f"{path} has ABI version {lib.mm_abi_version()}, expected {ABI_VERSION}; rebuild it")
    _declare(lib)
    _loaded[path] = lib
    return lib


def _declare(lib: ctypes.CDLL) -> None:
    """Argument and result types of the C interface (see the top of kernels.cpp)."""
    ptr, i32, f64 = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    lib.mm_last_error.restype = ctypes.c_char_p
    lib.mm_robot_new.restype = ptr
    lib.mm_robot_new.argtypes = [i32, ptr, ptr, ptr, ptr, ptr, ptr, ptr, i32, ptr, i32, ptr, i32, ptr, i32]
    lib.mm_robot_free.restype = None
    lib.mm_robot_free.argtypes = [ptr]
    lib.mm_terms.restype = None
    lib.mm_terms.argtypes = [ptr, ptr, ptr, ptr, ptr]
    lib.mm_integrate.restype = i32
    lib.mm_integrate.argtypes = [ptr, ptr, ptr, f64, i32, f64]
    lib.mm_configuration.restype = None
    lib.mm_configuration.argtypes = [ptr, ptr, ptr]
    lib.mm_set_points.restype = i32
    lib.mm_set_points.argtypes = [ptr, i32, ptr, ptr, ptr]
    lib.mm_outputs.restype = None
    lib.mm_outputs.argtypes = [ptr] * 8
    lib.mm_reduced_rnea.restype = None
    lib.mm_reduced_rnea.argtypes = [ptr] * 5
    lib.mm_decoupling.restype = i32
    lib.mm_decoupling.argtypes = [i32, i32, ptr, ptr, ptr, f64, ptr, ptr, ptr]
    lib.mm_set_whole_body_law.restype = i32
    lib.mm_set_whole_body_law.argtypes = [ptr, i32, ptr, ptr, f64, f64, ptr, ptr, ptr, f64, i32]
    lib.mm_whole_body.restype = i32
    lib.mm_whole_body.argtypes = [ptr, ptr, ptr]
