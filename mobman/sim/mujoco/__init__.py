"""An independent MuJoCo plant for mobman's controllers (optional: ``pip install 'mobman[mujoco]'``).

* :mod:`.mjcf`: the MJCF model of any :class:`mobman.core.model.MobileManipulator`, built from its
  Pinocchio model (bodies, joints, lumped inertias) and its URDF collision shapes (wheel and caster
  contacts), checked against Pinocchio when it is built (:func:`mjcf_model`); its parts are
  :mod:`.options` (:class:`MujocoOptions`, the ``mujoco`` import), :mod:`.bodies` (the body tree) and
  :mod:`.contacts` (the wheel and support spheres, :class:`ContactSphere`).
* :mod:`.plant`: :class:`MujocoPlant`, the :class:`mobman.sim.plants.Plant` that steps it.

Importing this package does not import MuJoCo; building a model does, and raises
:class:`mobman.errors.DependencyError` when it is missing.
"""

from mobman.sim.mujoco.contacts import ContactSphere
from mobman.sim.mujoco.mjcf import MujocoModel, mjcf_model
from mobman.sim.mujoco.options import MujocoOptions, mujoco_module
from mobman.sim.mujoco.plant import MujocoPlant

__all__ = ["ContactSphere", "MujocoModel", "MujocoOptions", "MujocoPlant", "mjcf_model", "mujoco_module"]
