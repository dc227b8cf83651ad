"""The run record (mobman.sim.record.RunInfo): built once by the run, carried typed, one JSON round trip."""

from __future__ import annotations

import dataclasses
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from mobman.control.clearance import ClearanceOptions
from mobman.control.gains import Gains
from mobman.control.whole_body import CoordinationGains
from mobman.description.limits import RobotLimits, urdf_limits
from mobman.description.obstacles import BoxObstacle, CylinderObstacle, World
from mobman.errors import InputError, MobmanError, RecordError, SimulationError
from mobman.sim.faults import Faults
from mobman.sim.metrics import check_limits, effort_units
from mobman.sim.options import SimulationOptions
from mobman.sim.record import Backends, PaperArm, RunInfo, RunLabel, RunOutcome
from mobman.sim.results import LOG_FIELDS, SimulationResult
from mobman.sim.simulation import build_full_mode, simulate_full_mode
from mobman.studies.scenarios import CASE_I, named_path, run_named, run_paper_case, whole_body_setup

ROOT = Path(__file__).resolve().parents[1]
_WORLD = World((CylinderObstacle((3.0, 1.0), 0.2, 0.5), BoxObstacle((-3.0, 2.0), (0.4, 0.3), 0.8, 0.3)))


def _custom_full_run() -> SimulationResult:
    """A full-mode run with every choice away from its default that a record holds as numbers."""
    setup = whole_body_setup("paper")
    return simulate_full_mode(
        setup.robot,
        named_path("circle", setup.start_point()),
        setup.preferred.reference_point_m,
        preferred_arm_q=setup.preferred.arm_q,
        gains=CoordinationGains(Gains((100.0, 90.0), 20), Gains(np.array([4.0, 5.0]), 4.0), 3, 2.5),
        weight=np.diag([1.0, 1.0, 2.0, 2.0]),
        faults=Faults(coordinate_noise=1e-4, torque_saturation=True, payload_kg=0.5, wheel_radius_error=0.01),
        options=SimulationOptions(duration_s=0.05, substeps=2, log_every=3, backend="python"),
        label=RunLabel(case="custom", extra={"operator": "lab A", "trial": 3, "checked": True, "note": None}),
    )


RUNS = {
    "paper case": lambda: run_paper_case(dataclasses.replace(CASE_I, duration_s=0.05)),
    "named paper": lambda: run_named("paper", "line", "paper", duration_s=0.05),
    "tiago limits": lambda: run_named("tiago", "step", duration_s=0.05, limits="urdf", backend="python"),
    "tiago clip": lambda: run_named("tiago", "step", duration_s=0.05, limits="urdf", limit_handling="clip"),
    "tiago avoiding": lambda: run_named("tiago", "circle", duration_s=0.05, limits="urdf", world=_WORLD),
    "tiago world only": lambda: run_named("tiago", "circle", duration_s=0.05, world=_WORLD, avoidance=False),
    "paper avoiding": lambda: run_named(
        "paper",
        "line",
        duration_s=0.05,
        world=_WORLD,
        clearance=ClearanceOptions(margin_m=0.08, arm_influence_m=0.15, vertex_band_m=None),
    ),  # fmt: skip
    "custom full": _custom_full_run,
}


@pytest.fixture(scope="module")
def runs():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {name: make() for name, make in RUNS.items()}


@pytest.mark.parametrize("name", list(RUNS))
def test_a_saved_result_gives_back_an_equal_record(runs, name, tmp_path):
    res = runs[name]
    info = res.info
    assert RunInfo.from_json(info.to_json()) == info
    assert RunInfo.from_dict(json.loads(info.to_json())) == info
    saved = res.save(tmp_path, "run")
    assert saved.json.read_text(encoding="utf-8") == info.to_json()  # the file is the record, nothing added
    back = SimulationResult.load(saved.npz)
    assert back.info == info and back.completed and hash(back.info) == hash(info)
    by_name = SimulationResult.load(tmp_path, "run")  # as it was saved: save(directory, name), load(directory, name)
    assert by_name.info == info and by_name.log.keys() == back.log.keys()
    again = back.save(tmp_path / "again", "run")
    assert again.json.read_bytes() == saved.json.read_bytes()


def test_a_loaded_result_rebuilds_its_robot_and_checks_its_limits(runs, tmp_path):
    res = runs["tiago avoiding"]
    res.save(tmp_path, "run")
    back = SimulationResult.load(tmp_path, "run")
    assert back.robot is None and back.has_robot and back.log.keys() == res.log.keys()  # the robot is not a field
    robot = back.rebuilt_robot()
    assert robot.name == res.robot.name and robot.arm_joint_names == res.robot.arm_joint_names
    assert robot.nv == res.robot.nv and robot.end_effector_frame_id == res.robot.end_effector_frame_id
    limits = urdf_limits(res.robot)
    assert urdf_limits(robot) == limits
    assert check_limits(back, limits) == check_limits(res, limits)  # the same verdict from disk
    assert effort_units(back) == effort_units(res)
    SimulationResult.load(tmp_path, "run").save(tmp_path, "again")  # a loaded result saved again keeps its robot
    assert SimulationResult.load(tmp_path, "again").rebuilt_robot().nv == robot.nv
    bare = SimulationResult(log=dict(res.log), info=res.info)  # a log saved without a robot
    bare.save(tmp_path, "bare")
    with pytest.raises(MobmanError, match="holds no robot"):
        check_limits(SimulationResult.load(tmp_path, "bare"), limits)


def test_the_record_holds_the_objects_the_run_used(runs):
    info = runs["tiago avoiding"].info
    assert info.world == _WORLD and runs["tiago avoiding"].world == _WORLD
    assert isinstance(info.gains, CoordinationGains) and isinstance(info.limits, RobotLimits)
    assert info.clearance == ClearanceOptions() and info.avoidance and info.world_start_margin_m == 0.0
    assert info.backends == Backends("python", "python", "python") or info.backends.plant == "native"
    assert info.limit_handling == "qp" and info.plant == "exact" and info.mode == "full"
    paper = runs["paper case"].info
    assert paper.gains == Gains(4.0, 4.0) and isinstance(paper.arm, PaperArm) and paper.arm.elbow_sign == -1.0
    assert paper.coordination is None and paper.world is None and paper.backends is None
    assert paper.label.case == CASE_I.name and paper.label.path_angle_deg == CASE_I.path_angle_deg
    outcome = paper.outcome
    assert outcome.completed and outcome.stopped is None and outcome.near_singular_samples == 0
    assert dict(outcome.log_fields) == {k: LOG_FIELDS[k] for k in runs["paper case"].log}
    custom = runs["custom full"].info
    assert custom.gains.end_effector == Gains((100.0, 90.0), 20) and custom.weight[2] == (0.0, 0.0, 2.0, 0.0)
    assert custom.label.extra == (("checked", True), ("note", None), ("operator", "lab A"), ("trial", 3))


def test_the_json_keeps_the_entries_it_always_had(runs):
    """The format is the one mobman wrote before the record was typed: the same keys (the caller's own entries
    alone sit under "extra")."""
    common = {
        "completed", "control_rate_hz", "first_near_singular_time_s", "gains", "integrator", "log_fields",
        "max_manipulability", "mode", "near_singular_samples", "options", "platform_parameters",
        "reference_point_pc_frame_m", "reference_point_platform_m", "robot",
    }  # fmt: skip
    full = common | {
        "actuation", "backend", "compensation", "coordination", "ee_dims", "faults", "law_backend", "limit_handling",
        "limits", "plant", "preferred_arm_q", "redundant", "sensing", "weight", "verdict",
    }  # fmt: skip
    paper_case = {"case", "title", "path_angle_deg", "path_speed_m_s", "platform_outline_m"}
    assert set(runs["paper case"].info.to_dict()) == common | {"arm"} | paper_case
    assert set(runs["named paper"].info.to_dict()) == common | {"arm", "case", "title", "path", "platform_outline_m"}
    world = {"world", "world_start_margin_m", "avoidance"}
    assert set(runs["tiago world only"].info.to_dict()) == full | world | {"case", "title", "path"}
    avoiding = runs["tiago avoiding"].info.to_dict()
    assert set(avoiding) == full | world | {"clearance", "distance_backend", "case", "title", "path"}
    assert avoiding["world"] == _WORLD.as_metadata() and avoiding["weight"] == "identity"
    assert avoiding["sensing"]["description"] == "exact" and avoiding["faults"]["description"] == "nominal"
    assert set(runs["custom full"].info.to_dict()) == full | {"case", "extra"}


def test_a_stopped_run_records_why(tmp_path):
    setup = whole_body_setup("paper")
    with pytest.raises(SimulationError) as caught:
        simulate_full_mode(
            setup.robot, named_path("circle", setup.start_point()), setup.preferred.reference_point_m,
            preferred_arm_q=setup.preferred.arm_q,
            options=SimulationOptions(duration_s=2.0, control_rate_hz=7.0, backend="python"),
        )  # fmt: skip
    partial = caught.value.partial_result
    assert not partial.completed and "diverged" in partial.info.outcome.stopped
    assert SimulationResult.load(partial.save(tmp_path, "stopped").npz).info == partial.info


def test_the_built_simulation_holds_the_record_without_an_outcome():
    setup = whole_body_setup("paper")
    sim = build_full_mode(
        setup.robot, named_path("line", setup.start_point()), setup.preferred.reference_point_m,
        preferred_arm_q=setup.preferred.arm_q, options=SimulationOptions(duration_s=0.02, backend="python"),
    )  # fmt: skip
    assert sim.info.outcome is None
    res = sim.run()
    assert dataclasses.replace(res.info, outcome=None) == sim.info  # the run adds its outcome, nothing else


# --------------------------------------------------------------------------- unknown and malformed files


def _edited(info: RunInfo, edit) -> str:
    data = json.loads(info.to_json())
    edit(data)
    return json.dumps(data)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.pop("max_manipulability"), "misses entry 'max_manipulability'"),
        (lambda d: d.update(colour="red"), "unknown entry 'colour'"),
        (lambda d: d["gains"]["end_effector"].update(kp="fast"), "entry 'gains.end_effector.kp' must be a number"),
        (lambda d: d["options"].update(substeps=1.5), "entry 'options.substeps' must be an integer"),
        (lambda d: d["options"].pop("backend"), "misses entry 'options.backend'"),
        (lambda d: d.update(control_rate_hz=500.0), "entry 'control_rate_hz' is 500.0 but options.control_rate_hz"),
        (lambda d: d.update(mode="hybrid"), "entry 'mode' must be one of ('paper', 'full')"),
        (lambda d: d.update(ee_dims=4), "ee_dims must be 2 or 3, got 4"),
        (lambda d: d["world"]["obstacles"][0].update(radius=-1.0), "entry 'world': obstacle 0 field 'radius'"),
        (lambda d: d.update(avoidance=False), "entry 'avoidance' is false but the record has 'clearance'"),
        (lambda d: d["limits"]["platform"].update(top_speed=1.0), "unknown entry 'limits.platform.top_speed'"),
        (lambda d: d["sensing"].update(odometry="yes"), "entry 'sensing.odometry' must be true or false"),
        (lambda d: d["log_fields"].update(t=3), "entry 'log_fields.t' must be a string"),
        (lambda d: d.update(weight="diagonal"), "entry 'weight' must be 'identity' or a list of rows"),
    ],
)
def test_a_malformed_record_is_refused_naming_the_entry(runs, edit, message):
    with pytest.raises(RecordError, match=re.escape(message)) as caught:
        RunInfo.from_json(_edited(runs["tiago avoiding"].info, edit), "run.json")
    assert str(caught.value).startswith("run.json")
    assert isinstance(caught.value, MobmanError)


def test_a_file_that_is_not_a_run_record_is_refused(tmp_path, runs):
    res = runs["paper case"]
    saved = res.save(tmp_path, "run")
    saved.json.write_text(json.dumps(_WORLD.as_metadata()), encoding="utf-8")  # a world file, not a record
    with pytest.raises(RecordError, match=r"run\.json is not a mobman run record .*found \['obstacles'\]"):
        SimulationResult.load(saved.npz)
    saved.json.write_text('{"mode": "paper",', encoding="utf-8")
    with pytest.raises(RecordError, match=r"run\.json is not valid JSON: .* at line 1 column"):
        SimulationResult.load(saved.npz)
    saved.json.write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(RecordError, match="not a mobman run record"):
        SimulationResult.load(saved.npz)
    saved.json.unlink()
    with pytest.raises(MobmanError, match="cannot read result"):
        SimulationResult.load(saved.npz)


def test_a_record_is_checked_when_it_is_made(paper_record, full_record):
    with pytest.raises(InputError, match="a paper-mode run has no coordination"):
        dataclasses.replace(paper_record, coordination="seed")
    with pytest.raises(InputError, match="gains must be a CoordinationGains"):
        dataclasses.replace(full_record, gains=Gains())
    with pytest.raises(InputError, match="limit_handling applies to a run with limits"):
        dataclasses.replace(full_record, limit_handling="qp")
    with pytest.raises(InputError, match="world_start_margin_m and clearance apply"):
        dataclasses.replace(full_record, clearance=ClearanceOptions())
    with pytest.raises(InputError, match="label extra entry 'x' must be"):
        RunLabel(extra={"x": [1, 2]})
    with pytest.raises(InputError, match="near_singular_samples must be an integer"):
        RunOutcome(completed=True, near_singular_samples=-1)
    assert RunLabel(extra={"b": 1, "a": np.float64(2.0)}).extra == (("a", 2.0), ("b", 1))


def test_a_log_without_a_record_has_no_record_to_save(tmp_path):
    res = SimulationResult({"t": np.zeros(2)})
    assert res.info is None and res.completed and res.world is None
    with pytest.raises(InputError, match="no run record"):
        res.save(tmp_path, "bare")


# --------------------------------------------------------------------------- nothing else reads it by key


def test_no_code_outside_the_record_module_reads_a_record_by_key():
    pattern = re.compile(r"metadata\[|\.metadata\.get\(")
    record = ROOT / "mobman" / "sim" / "record"
    found = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
        for path in sorted((ROOT / "mobman").rglob("*.py"))
        if record not in path.parents
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if pattern.search(line)
    ]
    assert not found, "read the run's record through mobman.sim.record.RunInfo:\n" + "\n".join(found)
    assert not hasattr(SimulationResult(log={}), "metadata")
