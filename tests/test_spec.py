"""The run specification (mobman.sim.spec): one frozen RunSpec builds every run, every combination rule checked
when it is made."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mobman.cli import main
from mobman.control.clearance import ClearanceOptions
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.description.limits import urdf_limits
from mobman.description.obstacles import CylinderObstacle, World
from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.options import SimulationOptions
from mobman.sim.simulation import build, simulate, simulate_full_mode, simulate_paper_mode
from mobman.sim.spec import LawSpec, PlantSpec, RunSpec
from mobman.studies.scenarios import named_path, named_spec, whole_body_setup

_FAR_WORLD = World((CylinderObstacle((5.0, 5.0), 0.2, 0.5),))
_VELOCITY = ActuationOptions(mode="velocity")


def _same_logs(a, b) -> bool:
    return a.log.keys() == b.log.keys() and all(np.array_equal(a.log[k], b.log[k]) for k in a.log)


def test_a_spec_runs_as_the_keyword_api_does():
    """simulate(spec) and the keyword functions that make the same spec give the same log, bit for bit."""
    setup = whole_body_setup("paper")
    opts = SimulationOptions(duration_s=0.3, backend="python")
    path = named_path("circle", setup.start_point())
    spec = RunSpec(
        setup.robot, path, LawSpec(setup.preferred.reference_point_m, preferred_arm_q=setup.preferred.arm_q),
        options=opts,
    )  # fmt: skip
    keyword = simulate_full_mode(
        setup.robot, path, setup.preferred.reference_point_m, preferred_arm_q=setup.preferred.arm_q, options=opts
    )
    assert _same_logs(simulate(spec), keyword)
    paper = RunSpec(setup.robot, path, LawSpec(setup.preferred.reference_point_m), mode="paper", options=opts)
    assert _same_logs(simulate(paper), simulate_paper_mode(setup.robot, path, setup.preferred.reference_point_m,
                                                            options=opts))  # fmt: skip


def test_named_spec_is_what_run_named_runs():
    from mobman.studies.scenarios import run_named

    kwargs = dict(duration_s=0.2, limits="urdf", backend="python")
    assert _same_logs(simulate(named_spec("tiago", "circle", **kwargs)), run_named("tiago", "circle", **kwargs))


def test_a_spec_is_frozen_and_replace_checks_again():
    spec = named_spec("tiago", "circle", duration_s=0.2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.mode = "paper"  # type: ignore[misc]
    clipped = spec.replace(law_limit_handling="clip", law_limits=urdf_limits(spec.robot))
    assert (clipped.law.limit_handling, spec.law.limit_handling) == ("clip", "qp")
    assert clipped.law.reference_point_m == spec.law.reference_point_m
    with pytest.raises(InputError, match="no coupling terms"):
        spec.replace(law_compensation="none", actuation=_VELOCITY)


def test_start_coordinates_default_to_the_preferred_posture():
    full = named_spec("tiago", "circle")
    assert np.array_equal(full.start_coords(), full.robot.neutral_coordinates(arm=np.array(full.law.preferred_arm_q)))
    setup = whole_body_setup("paper")
    paper = RunSpec(setup.robot, named_path("circle", setup.start_point()), LawSpec((0.3, 0.0)), mode="paper")
    arm = PlanarTwoLinkArm.from_robot(setup.robot).preferred_configuration()
    assert np.array_equal(paper.start_coords()[setup.robot.arm_v_indices], arm)


# Each row: the named_spec keywords of a combination that cannot run, and what the refusal says.
_REFUSED = [
    ({"mode": "paper", "limits": "urdf"}, "limits applies to full mode only"),
    ({"mode": "paper", "world": _FAR_WORLD}, "world applies to full mode only"),
    ({"mode": "paper", "plant": "mujoco"}, "plant applies to full mode only"),
    ({"mode": "paper", "compensation": "none"}, "compensation applies to full mode only"),
    ({"mode": "sideways"}, "mode must be"),
    ({"plant": "gazebo"}, "plant must be one of"),
    ({"compensation": "most"}, "compensation must be one of"),
    ({"coordination": "free"}, "coordination must be one of"),
    ({"limit_handling": "ignore"}, "limit_handling must be one of"),
    ({"limits": "urdf", "compensation": "none"}, "the limited law needs compensation=full"),
    ({"world": _FAR_WORLD, "compensation": "arm"}, "the limited law needs compensation=full"),
    ({"compensation": "platform", "actuation": _VELOCITY}, "no coupling terms to choose"),
    ({"clearance": ClearanceOptions()}, "clearance applies to a run that avoids"),
    ({"world": _FAR_WORLD, "avoidance": False, "clearance": ClearanceOptions()}, "clearance applies to a run"),
    ({"world": _FAR_WORLD, "limits": "urdf", "limit_handling": "clip"}, "obstacle avoidance needs limit_handling"),
    ({"world": World((CylinderObstacle((0.0, 0.0), 0.2, 0.5),))}, "overlaps the platform footprint"),
    ({"avoidance": "yes", "world": _FAR_WORLD}, "avoidance must be True or False"),
]


@pytest.mark.parametrize(("changes", "message"), _REFUSED, ids=[m for _, m in _REFUSED])
def test_every_combination_rule_is_checked_when_the_spec_is_made(changes, message):
    """The refusal comes from making the spec: nothing has been built, nothing has run."""
    changes = dict(changes)
    mode = changes.pop("mode", "full")
    with pytest.raises(InputError, match=message):
        named_spec("paper" if mode == "paper" else "tiago", "circle", mode, **changes)


def test_the_blocks_are_checked_by_type():
    spec = named_spec("paper", "circle")
    with pytest.raises(InputError, match="plant must be a mobman.sim.spec.PlantSpec"):
        spec.replace(plant="mujoco")
    with pytest.raises(InputError, match="full mode needs the arm's preferred posture"):
        spec.replace(law_preferred_arm_q=None)
    with pytest.raises(InputError, match="ee_dims must be 2 or 3"):
        spec.replace(law_ee_dims=4)
    with pytest.raises(InputError, match="build takes a mobman.sim.spec.RunSpec"):
        build("tiago")  # type: ignore[arg-type]
    assert spec.replace(plant=PlantSpec("exact")).plant == PlantSpec()


def test_velocity_mode_builds_no_torque_law_of_its_own():
    """The velocity interface's law takes the whole-body law's parts; no limited QP or compiled twin is built."""
    sim = build(named_spec("tiago", "circle", limits="urdf", actuation=_VELOCITY, duration_s=0.1))
    assert type(sim.controller).__name__ == "WholeBodyController"


def test_the_cli_names_its_flags_in_a_refused_combination(tmp_path, capsys):
    args = ["run", "--robot", "tiago", "--path", "circle", "--actuation", "velocity", "--compensation", "none"]
    assert main([*args, "--duration", "0.1", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--compensation full" in err and "--actuation torque" in err
    assert not (tmp_path / "out").exists()  # refused before any work, the output folder not made
