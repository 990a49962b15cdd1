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


# -- hostile input (issue 17): refused with ScenarioError, never converted or overflowed -------------------
@pytest.mark.parametrize("kwargs, match", [
    (dict(waypoints=[[0, 0], [10**400, 0]]), "too large"),
    (dict(kappa_max=10**400), "too large"),
    (dict(waypoints=[[0, 0], ["5", 0]]), "real numbers"),
    (dict(waypoints=[[0, 0], [True, 3]]), "real numbers"),
    (dict(waypoints=np.array([[0, 0], [1, 1]], dtype=bool)), "real numbers"),
    (dict(kappa_max="0.5"), "real number"),
    (dict(speed=np.bool_(True)), "real number"),
    (dict(meta=5), "meta must be a mapping"),
    (dict(meta={1: "a"}), "meta keys must be strings"),
    (dict(waypoints=[[-1e308, 0], [1e308, 0]]), "within"),
    (dict(waypoints=[[0, 0], [2e9, 0]]), "local frame"),
    (dict(waypoints=[[1e6, 0], [1e6 + 1e-6, 0]]), "apart"),
    (dict(waypoints=[[0, 0], [1e-12, 0]]), "apart"),
])
def test_hostile_scenarios_raise_scenario_error(kwargs, match):
    args = dict(waypoints=ROUTE, obstacles=[], kappa_max=0.5)
    args.update(kwargs)
    with pytest.raises(ScenarioError, match=match):
        Scenario(**args)


@pytest.mark.parametrize("args, match", [
    (([0, 0], 10**400), "too large"),
    (([0, 0], 1e308, 1e308), "safety radius"),
    (([0, 0], "5"), "real number"),
    (([0, 0], 5.0, True), "real number"),
    ((["1", 0], 5.0), "real numbers"),
    (([3e9, 0], 5.0), "within"),
])
def test_hostile_obstacles_raise_scenario_error(args, match):
    with pytest.raises(ScenarioError, match=match):
        Obstacle(*args)


def test_numbers_of_every_numeric_type_are_accepted():
    s = Scenario(np.array([[0, 0], [50, 0]], dtype=np.int32), [Obstacle(np.array([20.0, 1.0], np.float32),
                 np.int64(5), np.float64(1.0))], kappa_max=np.float32(0.5), speed=2)
    assert s.kappa_max == 0.5 and s.obstacles[0].safety_radius == 6.0 and s.waypoints.dtype == float
    # the shortest leg allowed scales with the coordinates: 1e-9 x 1e6 m = 1 mm at 1e6 m
    Scenario([[1e6, 0], [1e6 + 2e-3, 0]], kappa_max=0.5)


@pytest.mark.parametrize("d, match", [
    ({"waypoints": ROUTE}, r"lacks the field\(s\) \['kappa_max'\]"),
    ({"waypoints": ROUTE, "kappa_max": 0.5, "colour": "red"}, "unknown field"),
    ({"waypoints": ROUTE, "kappa_max": 0.5, "obstacles": 3}, "obstacles must be a list"),
    ({"waypoints": ROUTE, "kappa_max": 0.5, "obstacles": [5]}, "obstacle 0 must be a mapping"),
    ({"waypoints": ROUTE, "kappa_max": 0.5, "obstacles": [{"center": [1, 1]}]}, "obstacle 0 needs center and radius"),
    ({"waypoints": ROUTE, "kappa_max": 0.5, "obstacles": [{"center": [1, 1], "radius": 2},
                                                           {"center": [9, 9], "radius": -2}]}, "obstacle 1: .*> 0"),
    ({"waypoints": ROUTE, "kappa_max": -1}, "kappa_max must be > 0"),
    ([1, 2], "must be a mapping"),
])
def test_from_dict_names_the_bad_field(d, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario.from_dict(d)


GOOD_CASE = ('kappa_max = 0.5\nwaypoints = [[0.0, 0.0], [40.0, 0.0]]\n'
             'obstacles = [{center = [20.0, 1.0], radius = 5.0}]\n')


@pytest.mark.parametrize("text, match", [
    ("kappa_max = 0.5\nwaypoints = [[0.0, 0.0], [40.0, 0.0]\n", "not valid TOML"),
    ("kappa_max = 0.5\n", r"lacks the field\(s\) \['waypoints'\]"),
    ("waypoints = [[0.0, 0.0], [40.0, 0.0]]\n", "kappa_max"),
    ("kappa_max = 0.5\nwaypoints = 7\n", r"\(N, 2\)"),
    ('kappa_max = 0.5\nwaypoints = [[0.0, "0"], [40.0, 0.0]]\n', "real numbers"),
    (GOOD_CASE.replace("radius = 5.0", "r = 5.0"), "obstacle 0 needs center and radius"),
    (GOOD_CASE + "colour = 'red'\n", "unknown field"),
    (GOOD_CASE + "claim = 3\n", "claim must be a string"),
    (GOOD_CASE.replace("radius = 5.0", "radius = -5.0"), "obstacle 0: obstacle radius must be > 0"),
    (GOOD_CASE.replace("kappa_max = 0.5", "kappa_max = 0.0"), "kappa_max must be > 0"),
    (GOOD_CASE + "[meta]\nx = 1\n", "no meta field"),
    (GOOD_CASE.replace("[40.0, 0.0]", "[0.0, 0.0]"), "coincide"),
])
def test_each_malformed_case_file_gives_its_own_clear_error(tmp_path, text, match):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    good = tmp_path / "good.toml"
    good.write_text(GOOD_CASE)
    with pytest.raises(ScenarioError, match=match) as e:
        load_case(bad)
    assert str(bad) in str(e.value)  # the message names the file
    assert load_case(good).name == "good"  # a bad file beside it changes nothing
    assert load_case(str(good)).obstacles[0].safety_radius == 5.0


def test_missing_case_file_and_unknown_case_name():
    with pytest.raises(ScenarioError, match="cannot be read"):
        load_case("/nonexistent/x.toml")
    with pytest.raises(ScenarioError, match="available"):
        load_case("paper-VI")
