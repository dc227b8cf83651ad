"""Fuzz of two input surfaces, worlds and sweep configurations: any JSON ends in a value or a one-line InputError.

Each case mutates a valid document (a key dropped, renamed or added; a value replaced by another JSON value: strings,
huge and tiny numbers, non-finite floats, nested lists and objects) and reads it as a user's file is read. The reader
must return a valid object or refuse with :class:`mobman.errors.InputError` on one line; any other exception (a
traceback) fails the case. Hypothesis draws the mutants (its database off: the same cases on every machine).
"""

from __future__ import annotations

import copy
import json
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mobman.description.obstacles import World, world_from_data
from mobman.errors import InputError
from mobman.studies.sweep import SweepConfig

FUZZ = settings(max_examples=300, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])  # fmt: skip

WORLD = {"obstacles": [
    {"type": "cylinder", "center": [1.0, 0.5], "radius": 0.2, "height": 1.0},
    {"type": "box", "center": [-1.0, 2.0], "size": [0.4, 0.8], "height": 0.5, "yaw": 0.3},
]}  # fmt: skip
SWEEPS = [
    {"sampling": "grid", "duration_s": 1.0, "control_rate_hz": 200.0,
     "parameters": {"path_angle_deg": {"start": -90, "stop": 90, "step": 45}, "x_r": [0.4, 0.8], "kp": 4.0}},
    {"mode": "full", "robot": "tiago", "path": "circle", "sampling": "random", "samples": 3, "seed": 1,
     "duration_s": 0.5, "parameters": {"payload_kg": {"low": 0.0, "high": 3.0}, "speed_m_s": 0.3}},
]  # fmt: skip

#: Values a mutant may put anywhere: JSON's kinds, and the numbers that break naive readers.
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-(10**400), max_value=10**400)
    | st.sampled_from([0.0, -0.0, 1e-320, 1e308, -1e308, 1.5e308, math.inf, -math.inf, math.nan])
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)  # fmt: skip


def _paths(doc, prefix=()):
    """Every place in ``doc`` (nested dicts and lists): the key path to it."""
    yield prefix
    if isinstance(doc, dict):
        for key, value in doc.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(doc, list):
        for i, value in enumerate(doc):
            yield from _paths(value, (*prefix, i))


@st.composite
def mutants(draw, documents):
    """A document of ``documents`` with one to three places dropped, replaced, renamed or added to."""
    doc = copy.deepcopy(draw(st.sampled_from(documents)))
    for _ in range(draw(st.integers(1, 3))):
        places = [p for p in _paths(doc) if p]
        if not places:
            break
        path = draw(st.sampled_from(places))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        last = path[-1]
        action = draw(st.sampled_from(["drop", "replace", "rename", "add"]))
        if action == "drop":
            del parent[last]
        elif action == "replace":
            parent[last] = draw(json_values)
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = parent.pop(last)
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(json_values)
        else:
            parent.append(draw(json_values))
    return doc


def _read_as_a_file(doc):
    """The document as a user's file gives it: through JSON text (non-finite floats as JSON's NaN and Infinity)."""
    return json.loads(json.dumps(doc))


@FUZZ
@given(doc=mutants([WORLD]))
def test_a_world_is_read_or_refused_in_one_line(doc):
    try:
        world = world_from_data(_read_as_a_file(doc), "world")
    except InputError as refused:
        assert "\n" not in str(refused) and str(refused)
        return
    assert isinstance(world, World)


@FUZZ
@given(doc=mutants(SWEEPS))
def test_a_sweep_configuration_is_read_or_refused_in_one_line(doc):
    try:
        config = SweepConfig.from_dict(_read_as_a_file(doc))
    except InputError as refused:
        assert "\n" not in str(refused) and str(refused)
        return
    assert isinstance(config, SweepConfig)
    points = config.points()  # the points are made without a traceback too
    assert all("point_id" in p for p in points)
