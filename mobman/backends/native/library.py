"""Compile mobman's C++ kernels and distances into Python extension modules, and cache them.

The kernels are ``kernels.cpp`` and its parts, the distances ``distances.cpp``.

Each module is an :class:`Extension`: :data:`KERNELS` (the plant and the law, on Pinocchio's algorithms from
the pin wheel's ``libpinocchio_default.so``) and :data:`DISTANCES` (the clearances, linking coal's C++ library
from the same prefix); :func:`build`, :func:`load` and :func:`library_path` take one (the kernels by default)
and :func:`build_all` builds both, one after the other. What follows is said of the kernels; the distances'
module is built, keyed, cached and loaded the same way.

``kernels.cpp`` binds its kernels with pybind11 (module ``_kernels``): the compiler checks every
argument and result type, and the constants Python needs (status codes, joint codes) come from the
module itself. The module is built once per source (its three translation units and their header),
compiler, flags, header versions (Pinocchio, Eigen, Boost, pybind11, Python), linked library (path and
size), Python ABI and CPU, kept in the user's cache (``$MOBMAN_CACHE_DIR``, else
``$XDG_CACHE_HOME/mobman``, else ``~/.cache/mobman``) and loaded from there with importlib. Pinocchio's
algorithms (``rnea``, ``crba``, the kinematics and Jacobians), ``Model`` and ``Data`` are declared as the
explicit instantiations of ``libpinocchio_default.so`` (the library Pinocchio's Python bindings load; the
macro ``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION``, as Pinocchio's CMake export sets it) and linked from
there rather than compiled here, so the kernels share that library's ABI: they are compiled with the same
headers and without ``-march=native`` (see ``_FLAGS``).

Headers are looked up in this order: ``$MOBMAN_PINOCCHIO_INCLUDE`` and ``$MOBMAN_EIGEN_INCLUDE``
(one directory each), then the ``include`` directory of the installed ``pin`` wheel (its
``cmeel.prefix``, which also holds Boost and, with the ``cmeel-eigen`` package, Eigen), then
``/usr/include`` and ``/opt/openrobots/include``; pybind11's from the installed ``pybind11``
package (``pip install pybind11``, or the ``native`` extra), Python's from
``sysconfig.get_paths()["include"]`` (Debian's ``python3-dev`` package for the system Python).
The compiler is ``$CXX``, else ``c++``/``g++``/``clang++`` on the PATH. The toolchain and the
cache path are computed once per process (per value of these environment variables).

The translation units are compiled one at a time (each needs at most 1.2 GB; the kernels in one file
needed 4.7 GB) and linked, the pybind11 interface at -O1 (:attr:`Extension.light`). Building both modules from an
empty cache takes 69 s on an idle 2-core machine (the kernels 51 s, the distances 17 s), with a peak of 1.2 GB;
``mobman native build`` does it ahead of time (the set-up script runs it).
Concurrent builds (parallel sweep workers) wait on a file lock, the finished module is moved into place
atomically, and older builds for the same Python ABI are then removed from the cache.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pinocchio

from mobman.errors import BuildError

SOURCE = Path(__file__).with_name("kernels.cpp")
#: The kernels' other translation units and the header they share (kernels.hpp says which does what).
PARTS = (Path(__file__).with_name("kernels_plant.cpp"), Path(__file__).with_name("kernels_law.cpp"))
HEADERS = (Path(__file__).with_name("kernels.hpp"), Path(__file__).with_name("floor_grid.hpp"))
MODULE = "_kernels"  # PYBIND11_MODULE(_kernels, m) in kernels.cpp: the name importlib initializes
PREFIX = "mobman_native-"  # cached builds are PREFIX + key + EXT_SUFFIX
EXT_SUFFIX: str = sysconfig.get_config_var("EXT_SUFFIX") or ".so"  # this Python's ABI tag, e.g. .cpython-311-...so
PYBIND11_MIN = (2, 13)

# what Pinocchio's own CMake export sets for its users (variant of 25 joint types needs the larger MPL limits)
_DEFINES = (
    "NDEBUG",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
)
# The kernels' Pinocchio algorithms, Model and Data come from the pin wheel's libpinocchio_default.so (its CMake
# export defines this for the users of that library): declared, not instantiated, in kernels_plant.cpp.
_INSTANTIATED = ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",)
# No -march=native: that library is built for any x86-64 CPU, and with AVX enabled Eigen allocates its dynamic
# matrices with a larger alignment through its own allocator (even with EIGEN_MAX_ALIGN_BYTES=16), so that a
# vector the library allocates is freed by the wrong function here (a crash in Data's destructor). The kernels'
# Eigen objects cross between the translation units too, so all are compiled alike, as the library and the
# distances' module are.
_FLAGS = ("-O3", "-std=c++17", "-fPIC", "-shared", "-fvisibility=hidden", "-w")
_loaded: dict[Path, ModuleType] = {}


@dataclass(frozen=True)
class Extension:
    """One compiled module.

    Attributes:
        module: its name in ``PYBIND11_MODULE`` (the name importlib initializes).
        source: its C++ source.
        prefix: its cached builds are ``prefix + key + EXT_SUFFIX``.
        flags, defines: the compiler's flags and macro definitions.
        libraries: shared libraries it links (``-l``), looked up in :attr:`Toolchain.library_dirs` (with an rpath).
        lock: the file in the cache that serializes its builds.
        duration: how long a build takes, for the message.
        parts: its other translation units: each file is compiled alone (``source`` first), one after the other,
            and the objects are linked into the module.
        headers: its own headers (included by its sources): their contents go into the cache key.
        light: translation units compiled at -O1 instead of -O3: binding glue, whose speed does not show in a
            call (measured on the kernels' pybind11 interface: 16 s instead of 25 s to compile, the laws' latency
            unchanged within the benchmark's noise).
    """

    module: str
    source: Path
    prefix: str
    flags: tuple[str, ...]
    defines: tuple[str, ...]
    libraries: tuple[str, ...] = ()
    lock: str = "build.lock"
    duration: str = "about 50 s"
    parts: tuple[Path, ...] = ()
    headers: tuple[Path, ...] = ()
    light: tuple[Path, ...] = ()

    @property
    def sources(self) -> tuple[Path, ...]:
        """Its translation units, in the order they are compiled."""
        return (self.source, *self.parts)


#: The plant and the whole-body law, on Pinocchio's algorithms of libpinocchio_default.so (the pin wheel's prefix).
KERNELS = Extension(
    MODULE,
    SOURCE,
    PREFIX,
    _FLAGS,
    _DEFINES + _INSTANTIATED,
    ("pinocchio_default",),
    parts=PARTS,
    headers=HEADERS,
    light=(SOURCE,),
)
#: The distances of mobman.core.distances on coal's C++ library (libcoal.so of the pin wheel's prefix). Compiled
#: without -march=native, so that its Eigen types have the alignment coal was built with.
DISTANCES = Extension(
    "_distances",
    Path(__file__).with_name("distances.cpp"),
    "mobman_distances-",
    ("-O3", "-std=c++17", "-fPIC", "-shared", "-fvisibility=hidden", "-w"),
    ("NDEBUG",),
    ("coal",),
    "build-distances.lock",
    "about 15 s",
    headers=(Path(__file__).with_name("floor_grid.hpp"),),
)
EXTENSIONS = (KERNELS, DISTANCES)


@dataclass(frozen=True)
class Toolchain:
    """Where the compiler and the headers are.

    Attributes:
        compiler: path of the C++ compiler.
        include_dirs: header directories (Pinocchio, Boost, Eigen, pybind11, Python).
        version: the compiler's ``--version`` first line.
        library_dirs: where the shared libraries an extension links are looked up (the ``lib`` directory beside
            Pinocchio's headers, then the system's).
    """

    compiler: str
    include_dirs: tuple[str, ...]
    version: str
    library_dirs: tuple[str, ...] = ()


def cache_dir() -> Path:
    """The directory that holds built libraries."""
    if os.environ.get("MOBMAN_CACHE_DIR"):
        return Path(os.environ["MOBMAN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mobman"


def _candidate_include_dirs(pinocchio_include: str | None = None, eigen_include: str | None = None) -> list[Path]:
    out = [Path(d) for d in (pinocchio_include, eigen_include) if d]
    pkg = Path(pinocchio.__file__).resolve()
    for parent in pkg.parents:  # .../cmeel.prefix/lib/python3.X/site-packages/pinocchio/__init__.py
        if parent.name == "cmeel.prefix":
            out += [parent / "include", parent / "include" / "eigen3"]
            break
    out += [Path("/usr/include"), Path("/usr/include/eigen3"), Path("/opt/openrobots/include")]
    return out


def _pybind11_include() -> str:
    """pybind11's header directory, or a :class:`BuildError` saying how to install it."""
    try:
        import pybind11
    except ImportError:
        raise BuildError(
            "pybind11 is not installed (the native kernels are bound with it): pip install pybind11 "
            "(or pip install 'mobman[native]')"
        ) from None
    version = tuple(int(p) for p in re.findall(r"\d+", pybind11.__version__)[:2])
    if version < PYBIND11_MIN:
        raise BuildError(
            f"pybind11 {pybind11.__version__} is too old (>= {'.'.join(map(str, PYBIND11_MIN))} needed): "
            "pip install -U pybind11"
        )
    return str(pybind11.get_include())


def _python_include_dirs() -> list[str]:
    """This Python's C headers (``Python.h``, ``pyconfig.h``), or a :class:`BuildError` naming the package."""
    paths = sysconfig.get_paths()
    include = Path(paths["include"])
    if not (include / "Python.h").is_file():
        ver = f"{sys.version_info.major}.{sys.version_info.minor}"
        raise BuildError(
            f"Python's C headers are missing (no Python.h in {include}), the native kernels need them: "
            f"install the python3-dev package (Debian/Ubuntu: apt-get install python3-dev, or python{ver}-dev "
            f"for this Python {ver}; Fedora: python3-devel)"
        )
    return list(dict.fromkeys(str(Path(paths[k])) for k in ("include", "platinclude")))


def find_toolchain() -> Toolchain:
    """The compiler and header directories, or a :class:`BuildError` naming what is missing.

    Computed once per process for each value of ``$CXX``, ``$PATH``, ``$MOBMAN_PINOCCHIO_INCLUDE``
    and ``$MOBMAN_EIGEN_INCLUDE`` (it runs the compiler); a failure is not cached.
    """
    env = os.environ
    return _find_toolchain(
        env.get("CXX"), env.get("PATH"), env.get("MOBMAN_PINOCCHIO_INCLUDE"), env.get("MOBMAN_EIGEN_INCLUDE")
    )


@functools.cache
def _find_toolchain(
    cxx: str | None, search_path: str | None, pinocchio_include: str | None, eigen_include: str | None
) -> Toolchain:
    compiler = cxx or next(
        (p for p in (shutil.which(c, path=search_path) for c in ("c++", "g++", "clang++")) if p), None
    )
    if not compiler:
        raise BuildError("no C++ compiler found (set CXX or install g++); mobman falls back to Python")
    found: dict[str, Path] = {}
    candidates = _candidate_include_dirs(pinocchio_include, eigen_include)
    for d in candidates:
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
        raise BuildError(f"headers not found: {', '.join(missing)}{hint}; searched {[str(d) for d in candidates]}")
    binding_dirs = [_pybind11_include(), *_python_include_dirs()]
    try:
        version = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"the C++ compiler {compiler} does not run: {exc}") from None
    dirs = tuple(dict.fromkeys([*(str(found[k]) for k in ("pinocchio", "boost", "eigen")), *binding_dirs]))
    libs = [
        found["pinocchio"].parent / "lib",
        Path("/usr/lib/x86_64-linux-gnu"),
        Path("/usr/lib"),
        Path("/opt/openrobots/lib"),
    ]
    return Toolchain(
        compiler=compiler,
        include_dirs=dirs,
        version=version.splitlines()[0] if version else "",
        library_dirs=tuple(dict.fromkeys(str(d) for d in libs if d.is_dir())),
    )


# headers whose contents go into the cache key (a change rebuilds)
_STAMPED_HEADERS = (
    "pinocchio/config.hpp",
    "Eigen/src/Core/util/Macros.h",
    "boost/version.hpp",
    "pybind11/detail/common.h",
    "patchlevel.h",
    "pyconfig.h",
)


# and those of an extension that links a library (its version)
_LIBRARY_HEADERS = {"coal": "coal/config.hh", "pinocchio_default": "pinocchio/config.hpp"}


def _header_stamp(include_dirs: tuple[str, ...], extra: tuple[str, ...] = ()) -> str:
    """Versions of the headers that go into the build (a change rebuilds)."""
    parts = []
    for d in include_dirs:
        for rel in _STAMPED_HEADERS + extra:
            f = Path(d) / rel
            if f.is_file():
                parts.append(f"{rel}:{hashlib.sha256(f.read_bytes()).hexdigest()[:16]}")
    return ";".join(parts)


def _cpu_model() -> str:
    """The CPU the library is built on (a build for another CPU is kept apart)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    first_cpu = [ln for ln in lines if ln.startswith(("model name", "flags"))][:2]
    return "\n".join(first_cpu) or platform.machine() + " " + platform.processor()


def _library_file(tc: Toolchain, lib: str) -> Path | None:
    """``lib<lib>.so`` in the first of the toolchain's library directories that has it."""
    return next((Path(d) / f"lib{lib}.so" for d in tc.library_dirs if (Path(d) / f"lib{lib}.so").exists()), None)


def _library_stamp(tc: Toolchain, lib: str) -> str:
    """Which ``lib<lib>.so`` the build links: its resolved path and size (another wheel's rebuilds)."""
    found = _library_file(tc, lib)
    if found is None:
        return f"{lib}:missing"
    real = found.resolve()
    return f"{lib}:{real}:{real.stat().st_size}"


@functools.cache
def _build_key(tc: Toolchain, extension: Extension = KERNELS) -> str:
    """The hash of everything the build depends on (read once per process, toolchain and extension)."""
    stamped = tuple(_LIBRARY_HEADERS[lib] for lib in extension.libraries if lib in _LIBRARY_HEADERS)
    parts = [f.read_text() for f in (*extension.sources, *extension.headers)]
    parts += [tc.compiler, tc.version, " ".join(extension.flags + extension.defines)]
    parts += [f"light {f.name}" for f in extension.light]
    parts += [_library_stamp(tc, lib) for lib in extension.libraries]
    parts += [_header_stamp(tc.include_dirs, stamped)]
    return hashlib.sha256("\n".join([*parts, EXT_SUFFIX, _cpu_model()]).encode()).hexdigest()[:16]


def library_path(toolchain: Toolchain | None = None, extension: Extension = KERNELS) -> Path:
    """Where the extension module for this source, compiler, headers, Python and CPU is (or would be) cached."""
    tc = toolchain or find_toolchain()
    return cache_dir() / f"{extension.prefix}{_build_key(tc, extension)}{EXT_SUFFIX}"


def _link_arguments(tc: Toolchain, extension: Extension) -> list[str]:
    """``-L``, ``-l`` and rpath arguments for the libraries ``extension`` links.

    Raises:
        BuildError: naming a library that is in none of the toolchain's library directories.
    """
    out: list[str] = []
    for lib in extension.libraries:
        found = _library_file(tc, lib)
        if found is None:
            raise BuildError(
                f"lib{lib}.so not found in {list(tc.library_dirs)}: {extension.source.name} links it "
                "(the pin wheel ships it: pip install pin)"
            )
        where = str(found.parent)
        header = _LIBRARY_HEADERS.get(lib)
        if header and not any((Path(d) / header).is_file() for d in tc.include_dirs):
            raise BuildError(f"{header} not found in {list(tc.include_dirs)}: {extension.source.name} includes it")
        out += [f"-L{where}", f"-l{lib}", f"-Wl,-rpath,{where}"]
    return out


def _stale_builds(target: Path, prefix: str = PREFIX) -> list[Path]:
    """The other builds in ``target``'s directory that this Python would use.

    Those are the builds of its ABI tag and the untagged libraries of earlier mobman versions
    (``mobman_native-<key>.so``); other Pythons' are kept.
    """
    legacy = re.compile(re.escape(prefix) + r"[0-9a-f]{16}\.so")
    return [
        f
        for f in target.parent.glob(prefix + "*")
        if f != target and f.is_file() and (f.name.endswith(EXT_SUFFIX) or legacy.fullmatch(f.name))
    ]


def build(*, force: bool = False, verbose: bool = True, extension: Extension = KERNELS) -> Path:
    """Compile ``extension`` (the kernels by default) if it is not cached yet; return the extension module's path.

    After a successful build the older builds for this Python (:func:`_stale_builds`) are removed.

    Raises:
        BuildError: no compiler or headers (Pinocchio, Boost, Eigen, pybind11, Python, coal's for the distances),
            a library to link is missing, or the compiler failed (its output is in the message).
    """
    tc = find_toolchain()
    target = library_path(tc, extension)
    if target.is_file() and not force:
        return target
    link = _link_arguments(tc, extension)
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target.parent / extension.lock, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # a parallel worker may be building the same module
        if target.is_file() and not force:
            return target
        what = f"{', '.join(s.name for s in extension.sources)} ({extension.module})"
        if verbose:
            print(f"mobman: compiling {what} with {tc.compiler} (once; {extension.duration}) ...", file=sys.stderr)
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
            out = Path(tmp) / target.name
            compile_cmd = [tc.compiler, *extension.flags, *(f"-D{d}" for d in extension.defines)]
            compile_cmd += [f"-I{d}" for d in tc.include_dirs]
            objects = []
            # one compiler at a time: each translation unit's memory, not their sum, is the build's peak
            for k, source in enumerate(extension.sources):
                objects.append(str(Path(tmp) / f"{k}-{source.stem}.o"))
                light = source in extension.light
                flags = [("-O1" if f == "-O3" else f) for f in compile_cmd] if light else compile_cmd
                _run([*flags, "-c", str(source), "-o", objects[-1]], f"compiling {source.name}")
            _run([tc.compiler, *extension.flags, *objects, "-o", str(out), *link], f"linking {what}")
            os.replace(out, target)
        for stale in _stale_builds(target, extension.prefix):  # still under the lock: no other worker writes one
            stale.unlink(missing_ok=True)
        if verbose:
            print(f"mobman: {what} built in {time.perf_counter() - start:.0f} s: {target}", file=sys.stderr)
    return target


def _run(cmd: list[str], doing: str) -> None:
    """Run one compiler command, or raise a :class:`BuildError` with its output."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{doing} failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}\ncommand: " + " ".join(cmd))


def build_all(*, force: bool = False, verbose: bool = True) -> list[Path]:
    """:func:`build` of every extension (:data:`EXTENSIONS`), one after the other; their paths.

    One after the other, so that one compiler runs at a time.

    Raises:
        BuildError: the first extension that cannot be built (the others are still built).
    """
    paths: list[Path] = []
    first_error: BuildError | None = None
    for extension in EXTENSIONS:
        try:
            paths.append(build(force=force, verbose=verbose, extension=extension))
        except BuildError as exc:
            first_error = first_error or exc
    if first_error is not None:
        raise first_error
    return paths


def load(*, build_if_missing: bool = False, extension: Extension = KERNELS) -> ModuleType:
    """The loaded extension module (``_kernels`` by default; built first if ``build_if_missing``).

    Raises:
        BuildError: not built (and not asked to build), cannot be built, or cannot be loaded.
    """
    path = build(verbose=True, extension=extension) if build_if_missing else library_path(extension=extension)
    module = _loaded.get(path)
    if module is not None:
        return module
    if not path.is_file():
        raise BuildError(f"{extension.source.name} is not built yet ({path}); run `mobman native build`")
    name = f"mobman.backends.native.{extension.module}"
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    if spec is None:  # pragma: no cover - only for a path importlib cannot represent
        raise BuildError(f"cannot load {path}: no module spec")
    try:
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except ImportError as exc:
        raise BuildError(f"cannot load {path}: {exc}") from None
    _loaded[path] = module
    return module
