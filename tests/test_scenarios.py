"""Scenario model: validation with clear messages, immutability, value semantics, case files."""

import pickle

import numpy as np
import pytest

from scenarios import Obstacle, Scenario, ScenarioError, case_names, load_case

ROUTE = [[0, 0], [50, 0], [50, 50]]


@pytest.mark.parametrize("kwargs, match", [
    (dict(waypoints=[[0, 0]]), "at least 2 waypoints"),
    (dict(waypoints=[[0, 0], [1, np.nan]]), "finite"),
    (dict(waypoints=[[0, 0], [np.inf, 1]]), "finite"),
    (dict(waypoints=[[0, 0], [0, 0], [1, 1]]), "coincide"),
    (dict(waypoints=[0, 1, 2]), r"\(N, 2\)"),
    (dict(waypoints=[[0, 0, 0], [1, 1, 1]]), r"\(N, 2\)"),
    (dict(waypoints="abc"), "array"),
    (dict(kappa_max=0.0), "kappa_max must be > 0"),
    (dict(kappa_max=-1.0), "kappa_max must be > 0"),
    (dict(kappa_max=float("nan")), "finite"),
    (dict(kappa_max="x"), "real number"),
    (dict(kappa_max=True), "real number"),
    (dict(speed=0.0), "speed must be > 0"),
    (dict(obstacles=[object()]), "Obstacle objects"),
    (dict(obstacles=3), "iterable"),
    (dict(name=5), "name must be a string"),
])
def test_bad_scenarios_raise_scenario_error(kwargs, match):
    args = dict(waypoints=ROUTE, obstacles=[], kappa_max=0.5)
    args.update(kwargs)
    with pytest.raises(ScenarioError, match=match):
        Scenario(**args)


@pytest.mark.parametrize("args, match", [
    (([0, 0], 0.0), "radius must be > 0"),
    (([0, 0], -1.0), "radius must be > 0"),
    (([0, 0], 1.0, -0.1), "margin must be >= 0"),
    (([0, 0, 0], 1.0), r"point \(x, y\)"),
    (([0, np.nan], 1.0), "finite"),
    (([0, 0], float("inf")), "finite"),
])
def test_bad_obstacles_raise_scenario_error(args, match):
    with pytest.raises(ScenarioError, match=match):
        Obstacle(*args)


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


def test_frozen_and_read_only():
    s = Scenario(ROUTE, [Obstacle([20, 1], 5, 1)], 0.5, name="x")
    with pytest.raises(AttributeError):
        s.kappa_max = 1.0
    with pytest.raises(ValueError):
        s.waypoints[0, 0] = 3.0
    with pytest.raises(AttributeError):
        s.obstacles[0].radius = 2.0
    with pytest.raises(ValueError):
        s.obstacles[0].center[0] = 2.0
    assert s.obstacles[0].safety_radius == 6.0
    assert s.waypoints.dtype == float and s.waypoints.shape == (3, 2)


def test_value_semantics_and_pickling():
    a = Scenario(ROUTE, [Obstacle([20, 1], 5, 1)], 0.5, name="x", meta={"seed": 3})
    b = Scenario(np.array(ROUTE, float), (Obstacle((20.0, 1.0), 5.0, 1.0),), 0.5, name="x")
    assert a == b and hash(a) == hash(b)
    assert a != a.with_(kappa_max=1.0)
    c = pickle.loads(pickle.dumps(a))
    assert c == a and c.meta == {"seed": 3}
    assert Scenario.from_dict(a.to_dict()) == a
    assert a.route_length == pytest.approx(100.0)
    assert a.start_heading == pytest.approx(0.0) and a.end_heading == pytest.approx(np.pi / 2)


def test_paper_cases_load():
    assert case_names() == ["paper-I", "paper-II", "paper-III", "paper-IV", "paper-V"]
    for name in case_names():
        s = load_case(name)
        assert s.name == name
        assert len(s.obstacles) == 1
        o = s.obstacles[0]
        assert (o.radius, o.margin) == (5.0, 1.0)
        assert s.kappa_max == (1.0 if name == "paper-V" else 0.5)
        assert s.meta["claim"]
    iv, v = load_case("paper-IV"), load_case("paper-V")
    assert np.array_equal(iv.waypoints, v.waypoints) and iv.obstacles == v.obstacles
    assert len(load_case("paper-III").waypoints) >= 5  # the lawnmower
    with pytest.raises(ScenarioError, match="no case named"):
        load_case("paper-VI")


def test_from_dict_rejects_malformed_descriptions():
    with pytest.raises(ScenarioError, match="mapping"):
        Scenario.from_dict([1, 2])
    with pytest.raises(ScenarioError, match="obstacle"):
        Scenario.from_dict({"waypoints": ROUTE, "kappa_max": 0.5, "obstacles": [3]})
    with pytest.raises(ScenarioError, match="lacks the field"):
        Scenario.from_dict({"waypoints": ROUTE})
