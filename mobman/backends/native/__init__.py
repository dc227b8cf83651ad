"""mobman's compiled kernels: RK4 plant, output kinematics and torque in C++ on Pinocchio's templates.

:mod:`mobman.backends.native.library` compiles ``kernels.cpp`` once into a Python extension module
(pybind11) in the user's cache (``mobman native build``) and loads it; :mod:`mobman.backends.native.model`
drives it. Simulations use it when it is
built (``SimulationOptions(backend="auto")``) and fall back to Python otherwise.
"""

from mobman.backends.native.library import build, find_toolchain, library_path
from mobman.backends.native.model import BACKENDS, Backend, NativeModel, native_model

__all__ = ["BACKENDS", "Backend", "NativeModel", "build", "find_toolchain", "library_path", "native_model"]
