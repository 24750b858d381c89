"""Every value of a scenario file is checked when it is loaded (issue 12, round 2).

Each class of bad input gets a :class:`ScenarioError` (or another :class:`PredikError`) whose
message names the key with its section and the bad value, never a traceback and never a
silent acceptance: unknown keys (in every table, ``[options.*]`` and ``solver_settings``
included), booleans and strings where numbers belong, meaningless settings, URDF models without
a joint to move, and no wrong refusal of a reachable start inside narrow bounds.
"""

from __future__ import annotations

import copy
import re
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from predik.cli.main import main
from predik.exceptions import InvalidInputError, ScenarioError, WorkspaceError
from predik.scenarios import builtin_scenarios, load_scenario, scenario_from_dict

HAS_PINOCCHIO = find_spec("pinocchio") is not None


def _example(path: Path) -> Any:
    """An example file as a test parameter: URDF robots need Pinocchio (the [robots] extra)."""
    urdf = 'type = "urdf"' in path.read_text(encoding="utf-8")
    robots = [pytest.mark.robots, pytest.mark.skipif(not HAS_PINOCCHIO, reason="needs Pinocchio")]
    return pytest.param(path, id=path.name, marks=robots if urdf else ())


EXAMPLES = [
    _example(path)
    for path in sorted((Path(__file__).parents[1] / "examples" / "scenarios").glob("*.toml"))
]

LINE = {"path": "line", "start": [2.0, 0.5], "end": [1.5, 1.0], "duration": 1.0}
CIRCLE = {"path": "circle", "center": [0.0, 2.0], "radius": 0.5, "duration": 1.0}
WAYPOINTS = {"path": "waypoints", "points": [[2.0, 0.5], [1.5, 1.0]], "duration": 1.0}
BASE: dict[str, Any] = {"robot": {"link_lengths": [1.0, 1.0, 1.0]}, "task": LINE}
GRIDS = {
    "growing": {"n_control": 4, "factor": 8.0},
    "starts": {"step_starts": [0.0, 0.001, 0.002], "prediction_times": [0.001, 0.002, 0.004]},
    "ends": {"control_ends": [0.001, 0.002], "prediction_times": [0.001, 0.002, 0.004]},
    "geometric": {"n_control": 3, "n_prediction": 10, "prediction_horizon": 0.1},
}


def scenario(section: str = "", key: str = "", value: Any = None, **tables: Any) -> dict:
    """BASE with ``tables`` replacing whole sections, then ``section.key = value`` set.

    ``section`` is a dotted path of tables, e.g. ``"controller.grid"`` or ``"options.pinv"``;
    ``""`` sets a top-level key.
    """
    data = copy.deepcopy({**BASE, **tables})
    if key:
        table = data
        for name in filter(None, section.split(".")):
            table = table.setdefault(name, {})
        table[key] = value
    return data


def refused(data: dict, *fragments: str) -> str:
    """Load ``data``; assert a ScenarioError whose message holds every fragment; return it."""
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data)
    message = str(caught.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def where(section: str) -> str:
    """How a message names a section: ``"[task]"``, ``"[controller.grid]"``."""
    return f"[{section}]"


# 1. Unknown keys, in every table ----------------------------------------------------------

UNKNOWN_KEYS = [
    ("robot", {}, "link_length"),
    ("bounds", {}, "velocity_maximum"),
    ("bounds", {}, "position"),  # no symmetric position key
    ("task", {}, "radius"),  # a circle's key on a line
    ("task", {"task": CIRCLE}, "points"),
    ("task", {"task": WAYPOINTS}, "end"),
    ("task", {"task": {**LINE, "timing": "quintic"}}, "acceleration"),
    ("initial", {}, "q0"),
    ("controller", {}, "range_wieght"),
    ("controller", {}, "horizon"),
    ("controller.grid", {"controller": {"grid": dict(GRIDS["growing"])}}, "n_prediction"),
    ("controller.grid", {"controller": {"grid": dict(GRIDS["starts"])}}, "control_ends"),
    ("controller.grid", {"controller": {"grid": dict(GRIDS["ends"])}}, "factor"),
    ("controller.grid", {"controller": {"grid": dict(GRIDS["geometric"])}}, "prediction_times"),
    ("options.local-qp", {}, "rate_limt"),
    ("options.local-qp", {}, "order"),  # chosen by the command line, not the file
    ("options.pinv", {}, "centring_gain"),
]


@pytest.mark.parametrize(("section", "tables", "key"), UNKNOWN_KEYS)
def test_an_unknown_key_is_named_with_its_table_and_the_allowed_keys(
    section: str, tables: dict, key: str
) -> None:
    message = refused(scenario(section, key, 1.0, **tables), repr(key), where(section))
    assert re.search(r"allowed( keys)?: \w", message)


@pytest.mark.parametrize("key", ["bogus", "Name", "paper-claims"])
def test_an_unknown_top_level_key_is_named(key: str) -> None:
    refused(scenario("", key, 1), f"unknown key {key!r} in the scenario file", "allowed keys")


@pytest.mark.parametrize("kind", ["unknown-kind", "local_qp", "predictive", "pink"])
def test_an_options_table_no_controller_reads_is_refused(kind: str) -> None:
    message = refused(scenario(f"options.{kind}", "clik_gain", 10.0), f"[options.{kind}]")
    assert "[options.local-qp], [options.pinv]" in message


def test_an_options_entry_that_is_not_a_table_is_refused() -> None:
    refused(scenario("options", "local-qp", 3), "[options] local-qp must be a table", "got 3")


SOLVER_SETTINGS = [
    ("daqp", "primal_tl"),
    ("daqp", "eps_abs"),  # OSQP's, not DAQP's
    ("osqp", "primal_tol"),
    ("proxqp", "eps_rel"),
    ("qpoases", "iter_limit"),
]


def installed(solver: str) -> bool:
    module = {"daqp": "daqp", "osqp": "osqp", "proxqp": "proxsuite", "qpoases": "casadi"}[solver]
    return find_spec(module) is not None


@pytest.mark.parametrize(("solver", "key"), SOLVER_SETTINGS)
@pytest.mark.parametrize("section", ["controller", "options.local-qp"])
def test_an_unknown_solver_setting_is_named_with_the_solver_and_its_settings(
    solver: str, key: str, section: str
) -> None:
    if not installed(solver):
        pytest.skip(f"{solver} is not installed")
    data = scenario(section, "solver_settings", {key: 1.0})
    table = data["controller"] if section == "controller" else data["options"]["local-qp"]
    table["solver"] = solver
    message = refused(
        data, where(section), f"unknown key {key!r} in solver_settings of the QP solver {solver!r}"
    )
    assert "its settings: " in message


def test_the_known_solver_settings_are_accepted() -> None:
    settings = {"primal_tol": 1e-7, "iter_limit": 500, "w_soft": 10.0, "rho_soft": 1e-3}
    loaded = scenario_from_dict(scenario("controller", "solver_settings", settings))
    assert loaded.tuning.solver_settings == settings


@pytest.mark.parametrize("section", ["controller", "options.local-qp"])
@pytest.mark.parametrize("value", ["cplex", "DAQP"])
def test_an_unknown_solver_is_refused_when_the_file_is_loaded(section: str, value: str) -> None:
    refused(scenario(section, "solver", value), where(section), "unknown QP solver", repr(value))


LINE_TOML = (
    "[robot]\nlink_lengths = [1.0, 1.0, 1.0]\n"
    '[task]\npath = "line"\nstart = [2.0, 0.5]\nend = [1.5, 1.0]\nduration = 1.0\n'
)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        # The predictive controller runs: the local QP's table is checked all the same.
        ("[options.local-qp]\nrate_limt = true\n", "unknown option 'rate_limt'"),
        ("[options.unknown-kind]\nx = 1\n", "[options.unknown-kind] is read by no controller"),
        ("[controller.solver_settings]\nprimal_tl = 1e-6\n", "unknown key 'primal_tl' in solver"),
        ("[bounds]\njerk = 0.0\n", "[bounds] joint 1 can never move"),
        ("[controller]\nsample_time = true\n", "[controller] sample_time must be a number"),
        ('[controller]\ngrid = { step_starts = "0,1" }\n', "step_starts must hold numbers"),
    ],
)
def test_predik_run_refuses_a_bad_file_without_a_traceback(
    extra: str, message: str, tmp_path: Path
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(LINE_TOML + extra, encoding="utf-8")
    result = CliRunner().invoke(main, ["run", str(path), "--duration", "0.01"])
    assert result.exit_code == 1, result.output
    assert isinstance(result.exception, SystemExit)
    assert message in " ".join(result.output.split())
    assert "Traceback" not in result.output


# 2. Booleans and strings where numbers belong --------------------------------------------

# (section, tables replacing whole sections, key, a good value of that key)
NUMERIC_KEYS = [
    ("robot", {}, "link_lengths", [1.0, 1.0, 1.0]),
    ("bounds", {}, "position_min", [-3.0, -3.0, -3.0]),
    ("bounds", {}, "position_max", 3.0),
    ("bounds", {}, "velocity", 4.0),
    ("bounds", {}, "velocity_max", [4.0, 4.0, 4.0]),
    ("bounds", {}, "acceleration", 100.0),
    ("bounds", {}, "jerk_min", -1e4),
    ("task", {}, "start", [2.0, 0.5]),
    ("task", {}, "end", [1.5, 1.0]),
    ("task", {}, "duration", 1.0),
    ("task", {}, "acceleration_time", 0.2),
    ("task", {"task": CIRCLE}, "center", [0.0, 2.0]),
    ("task", {"task": CIRCLE}, "radius", 0.5),
    ("task", {"task": CIRCLE}, "start_angle", 0.0),
    ("task", {"task": CIRCLE}, "turns", 1.0),
    ("task", {"task": CIRCLE}, "basis", [[1.0, 0.0], [0.0, 1.0]]),
    ("task", {"task": WAYPOINTS}, "points", [[2.0, 0.5], [1.5, 1.0]]),
    ("initial", {}, "q", [0.0, 0.5, 0.5]),
    ("controller", {}, "sample_time", 1e-3),
    ("controller", {}, "input_weight", 5e-3),
    ("controller", {}, "range_weight", [1.0, 1.0, 1.0]),
    ("controller", {}, "range_reference", [0.0, 0.5, 0.5]),
    ("controller", {}, "clik_gain", 100.0),
    ("controller", {}, "task_penalty", 1e4),
    ("controller", {}, "start_tolerance", 1e-3),
    ("controller", {}, "order", 2),
    ("controller", {}, "relinearize", 1),
    ("controller.grid", {"controller": {"grid": dict(GRIDS["growing"])}}, "n_control", 4),
    ("controller.grid", {"controller": {"grid": dict(GRIDS["growing"])}}, "factor", 8.0),
    (
        "controller.grid",
        {"controller": {"grid": dict(GRIDS["starts"])}},
        "step_starts",
        [0.0, 0.001, 0.002],
    ),
    (
        "controller.grid",
        {"controller": {"grid": dict(GRIDS["ends"])}},
        "control_ends",
        [0.001, 0.002],
    ),
    (
        "controller.grid",
        {"controller": {"grid": dict(GRIDS["ends"])}},
        "prediction_times",
        [0.001, 0.002, 0.004],
    ),
    (
        "controller.grid",
        {"controller": {"grid": dict(GRIDS["geometric"])}},
        "prediction_horizon",
        0.1,
    ),
    (
        "controller.grid",
        {"controller": {"grid": dict(GRIDS["geometric"])}},
        "control_horizon",
        0.01,
    ),
    ("options.local-qp", {}, "input_weight", 5e-3),
    ("options.local-qp", {}, "range_reference", [0.0, 0.5, 0.5]),
    ("options.local-qp", {}, "range_gain", [1.0, 1.0, 1.0]),
    ("options.local-qp", {}, "range_damping", 2.0),
    ("options.local-qp", {}, "clik_gain", 50.0),
    ("options.local-qp", {}, "sample_time", 1e-3),
    ("options.pinv", {}, "centering_gain", 10.0),
    ("options.pinv", {}, "rcond", 1e-6),
    ("options.pinv", {}, "start_tolerance", 1e-3),
]


def bad_values(good: Any) -> list[tuple[Any, Any]]:
    """(bad value, the element a message must show) for a good value: a bool or a string in
    place of the number, or inside the list (first and last entry)."""
    if not isinstance(good, list):
        return [(True, True), (False, False), (str(good), str(good))]
    flat = np.asarray(good, dtype=float)
    first = copy.deepcopy(good)
    last = copy.deepcopy(good)
    if flat.ndim == 1:
        first[0], last[-1] = True, "1.0"
    else:
        first[0][0], last[-1][-1] = True, "1.0"
    return [(True, True), (",".join(map(str, flat.ravel())), None), (first, True), (last, "1.0")]


CASES = [
    pytest.param(section, tables, key, bad, shown, id=f"{section}.{key}={bad!r}")
    for section, tables, key, good in NUMERIC_KEYS
    for bad, shown in bad_values(good)
]


@pytest.mark.parametrize(("section", "tables", "key", "good"), NUMERIC_KEYS)
def test_the_good_values_load(section: str, tables: dict, key: str, good: Any) -> None:
    scenario_from_dict(scenario(section, key, good, **tables))


@pytest.mark.parametrize(("section", "tables", "key", "bad", "shown"), CASES)
def test_a_bool_or_a_string_where_a_number_belongs_is_named(
    section: str, tables: dict, key: str, bad: Any, shown: Any
) -> None:
    message = refused(scenario(section, key, bad, **tables), f"{where(section)} {key}")
    assert repr(bad if shown is None else shown) in message


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [
        ("", "name", 3),
        ("", "description", ["a"]),
        ("", "paper_claims", "yes"),
        ("robot", "type", 1),
        ("task", "type", True),
        ("task", "path", 2),
        ("task", "timing", 5),
        ("task", "axes", 3),
        ("controller", "tail", 0),
        ("controller", "cost", True),
        ("controller", "solver", 1),
        ("controller", "solver_settings", "primal_tol = 1e-6"),
        ("controller", "rate_limit", 1),
        ("controller", "velocity_rate_limit", "true"),
        ("controller", "soft_beyond_control_horizon", 0),
        ("controller", "grid", 10),
        ("options.local-qp", "rate_limit", 1),
        ("options.local-qp", "solver", 2),
        ("options.local-qp", "solver_settings", 3),
    ],
)
def test_a_value_of_another_type_is_named(section: str, key: str, value: Any) -> None:
    refused(scenario(section, key, value), key, repr(value))


@pytest.mark.parametrize(
    ("setting", "value"),
    [("primal_tol", "1e-6"), ("primal_tol", True), ("iter_limit", 2.5), ("iter_limit", False)],
)
def test_a_solver_setting_of_the_wrong_type_is_named(setting: str, value: Any) -> None:
    data = scenario("controller", "solver_settings", {setting: value})
    refused(data, "[controller]", f"solver_settings.{setting} of the QP solver 'daqp'", repr(value))


@pytest.mark.parametrize(
    ("section", "tables", "key", "value"),
    [
        ("task", {"task": CIRCLE}, "radius", float("nan")),
        ("task", {"task": CIRCLE}, "radius", float("inf")),
        ("task", {"task": CIRCLE}, "center", [float("nan"), 2.0]),
        ("task", {}, "duration", float("inf")),
        ("bounds", {}, "velocity", float("nan")),
        ("initial", {}, "q", [float("nan"), 0.0, 0.0]),
        ("controller", {}, "sample_time", float("inf")),
        ("controller", {}, "clik_gain", float("nan")),
        ("controller", {}, "solver_settings", {"primal_tol": float("nan")}),
        ("options.local-qp", {}, "range_gain", float("nan")),
    ],
)
def test_nan_or_inf_where_a_finite_number_belongs_is_named(
    section: str, tables: dict, key: str, value: Any
) -> None:
    message = refused(scenario(section, key, value, **tables), where(section), key)
    assert re.search(r"nan|NaN|inf|finite", message)


# 3. Meaningless settings -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["velocity", "acceleration", "jerk"])
@pytest.mark.parametrize("joint", [1, 2, 3])
def test_a_joint_that_can_never_move_is_refused_with_its_number(name: str, joint: int) -> None:
    limits = [4.0, 4.0, 4.0]
    limits[joint - 1] = 0.0
    refused(scenario("bounds", name, limits), f"joint {joint} can never move", name)


@pytest.mark.parametrize("name", ["acceleration", "jerk"])
@pytest.mark.parametrize("side", ["min", "max"])
def test_an_acceleration_or_jerk_range_on_one_side_of_zero_is_refused(name: str, side: str) -> None:
    refused(
        scenario("bounds", f"{name}_{side}", 0.0), "joint 1 could never come back to rest", name
    )


@pytest.mark.parametrize("name", ["velocity", "acceleration", "jerk"])
def test_a_negative_symmetric_bound_is_refused(name: str) -> None:
    refused(
        scenario("bounds", name, [4.0, -4.0, 4.0]),
        f"[bounds] {name} must not be negative",
        "-4.0",
        "joint 2",
    )


@pytest.mark.parametrize(
    ("grid", "sample_time", "fragments"),
    [
        ({"control_ends": [0.001, 0.004], "prediction_times": [0.004]}, 0.002, ("0.001", "0.002")),
        (
            {"step_starts": [0.0, 0.001, 0.004], "prediction_times": [0.01]},
            0.002,
            ("step_starts[1] = 0.001", "sample_time = 0.002"),
        ),
    ],
)
def test_a_sample_time_longer_than_the_first_step_is_refused(
    grid: dict, sample_time: float, fragments: tuple[str, ...]
) -> None:
    data = scenario(controller={"grid": grid, "sample_time": sample_time})
    refused(data, "[controller.grid]", "shorter than sample_time", *fragments)


@pytest.mark.parametrize(
    ("section", "tables", "key", "value", "fragment"),
    [
        ("task", {}, "duration", 0.0, "[task] duration must be a finite positive number"),
        ("task", {}, "duration", -1.0, "[task] duration must be a finite positive number"),
        ("task", {}, "duration", 5e-4, "shorter than [controller] sample_time = 0.001"),
        ("task", {}, "acceleration_time", 0.8, "[task] acceleration_time must be at most"),
        ("task", {}, "end", [2.0, 0.5], "[task] end - start must be a non-zero vector"),
        ("task", {"task": CIRCLE}, "radius", 0.0, "[task] radius must be a finite positive"),
        ("task", {"task": CIRCLE}, "radius", -0.5, "[task] radius must be a finite positive"),
        ("task", {"task": CIRCLE}, "turns", 0.0, "[task] turns must be non-zero"),
        ("task", {"task": WAYPOINTS}, "points", [], "[task] points must be a list of at least 2"),
        ("task", {"task": WAYPOINTS}, "points", [[2.0, 0.5]], "at least 2 points"),
        ("task", {}, "axes", "", "[task] axes must be distinct letters of 'xy'"),
        ("task", {}, "axes", "z", "[task] axes must be distinct letters of 'xy'"),
        ("task", {}, "axes", "xx", "[task] axes must be distinct letters of 'xy'"),
        ("task", {}, "path", "spiral", "unknown path 'spiral' in [task]"),
        ("task", {}, "timing", "cubic", "unknown timing 'cubic' in [task]"),
        ("controller", {}, "order", 0, "[controller] order must be 1, 2 or 3, got 0"),
        ("controller", {}, "order", 4, "[controller] order must be 1, 2 or 3, got 4"),
        ("controller", {}, "sample_time", 0.0, "[controller] sample_time must be a finite"),
        ("controller", {}, "start_tolerance", 0.0, "[controller] start_tolerance must be"),
        ("controller", {}, "relinearize", -1, "[controller] relinearize must be a non-negative"),
        ("controller", {}, "tail", "hlod", "[controller] tail must be one of"),
        (
            "controller",
            {},
            "grid",
            "tabel1",
            "[controller] grid must be 'table1', 'four-step', 'doubling'",
        ),
        ("controller", {}, "grid", {}, "[controller.grid] must give the keys of one grid form"),
        ("controller", {}, "grid", {"n_control": 4}, "must give the keys of one grid form"),
        ("controller.grid", {"controller": {"grid": {"factor": 2.0}}}, "n_control", 0, ">= 1"),
        (
            "controller.grid",
            {"controller": {"grid": dict(GRIDS["geometric"])}},
            "n_prediction",
            0,
            "[controller.grid] n_prediction must be an integer >= 1, got 0",
        ),
        ("initial", {}, "q", [-4.0, 0.0, 0.0], "[initial] initial position of joint 1 is -4.0"),
        ("controller", {}, "range_reference", [0.0, 0.5], "must have shape (3,), got (2,)"),
        ("controller", {}, "range_weight", [1.0, 2.0], "range_weight must be a scalar or"),
        ("controller", {}, "cost", "effort", "[controller] unknown cost 'effort'"),
        (
            "controller",
            {"controller": {"cost": "minimum-effort"}},
            "range_reference",
            [0.0, 0.5, 0.5],
            "[controller] range_reference applies to cost = 'joint-range' only",
        ),
        ("options.local-qp", {}, "input_weight", 0.0, "[options.local-qp] input_weight must be"),
        ("options.pinv", {}, "rcond", 0.0, "[options.pinv] rcond must be a finite positive"),
    ],
)
def test_a_meaningless_value_is_refused(
    section: str, tables: dict, key: str, value: Any, fragment: str
) -> None:
    if section == "initial":
        tables = {"bounds": {"position_min": -3.0, "position_max": 3.0}}
    refused(scenario(section, key, value, **tables), fragment)


# 4. URDF robots without a joint to move ------------------------------------------------------

JOINT = (
    '<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>'
    '<limit lower="-2" upper="2" velocity="3" effort="1"/></joint>'
)


def write_urdf(folder: Path, joints: int) -> Path:
    """A planar chain of unit links with ``joints`` revolute joints, tip frame ``tip``."""
    links = [f"l{i}" for i in range(joints + 1)]
    body = [f'<link name="{link}"/>' for link in links] + ['<link name="tip"/>']
    body += [
        JOINT.format(name=f"j{i + 1}", parent=links[i], child=links[i + 1], x=float(i > 0))
        for i in range(joints)
    ]
    body.append(
        f'<joint name="weld" type="fixed"><parent link="{links[-1]}"/><child link="tip"/>'
        '<origin xyz="1 0 0"/></joint>'
    )
    path = folder / f"chain{joints}.urdf"
    path.write_text(f'<robot name="chain{joints}">{"".join(body)}</robot>', encoding="utf-8")
    return path


def urdf_scenario(urdf: Path, **robot: Any) -> dict:
    start = [1.5, 0.5, 0.0]
    return {
        "robot": {"type": "urdf", "urdf": str(urdf), "end_effector": "tip", **robot},
        "task": {"path": "line", "start": start, "end": [1.4, 0.6, 0.0], "duration": 1.0},
    }


@pytest.fixture
def chain(tmp_path: Path) -> Path:
    pytest.importorskip("pinocchio")
    return write_urdf(tmp_path, 2)


def test_a_urdf_without_a_movable_joint_says_so(tmp_path: Path) -> None:
    pytest.importorskip("pinocchio")
    message = refused(urdf_scenario(write_urdf(tmp_path, 0)), "[robot] no movable joint left")
    assert "only fixed" in message
    assert "workspace" not in message


@pytest.mark.parametrize("locked", [["j1", "j2"], {"j1": 0.0, "j2": 0.5}])
def test_locking_every_joint_says_none_is_left(chain: Path, locked: Any) -> None:
    data = urdf_scenario(chain, locked_joints=locked)
    refused(data, "[robot] no movable joint left", "j1, j2", "leave at least one joint free")


@pytest.mark.parametrize(
    ("robot", "fragments"),
    [
        ({"locked_joints": ["j3"]}, ("locked joint 'j3' is not in the model", "j1, j2")),
        ({"locked_joints": ["universe"]}, ("locked joint 'universe' is not in the model",)),
        ({"locked_joints": [1]}, ("locked_joints must be a list of joint names", "[1]")),
        ({"locked_joints": "j1"}, ("locked_joints must be a list of joint names", "'j1'")),
        ({"locked_joints": {"j1": "x"}}, ("[robot] locked_joints.j1 must be a number", "'x'")),
        ({"locked_joints": {"j1": True}}, ("[robot] locked_joints.j1 must be a number", "True")),
        ({"locked_joints": {"j1": 5.0}}, ("locked_joints.j1 = 5.0 lies outside", "[-2.0, 2.0]")),
        ({"free_joints": ["j1"]}, ("unknown key 'free_joints' in [robot]", "active_joints")),
        ({"end_effector": 3}, ("[robot] end_effector must be a string, got 3",)),
        ({"end_effector": "hand"}, ("end_effector frame 'hand' is not in", "tip")),
        ({"acceleration": 0.0}, ("acceleration bounds must be positive", "for joint 1")),
        ({"jerk": [1.0, -1.0]}, ("jerk bounds must be positive, got -1.0 for joint 2",)),
        ({"acceleration": [1.0, True]}, ("[robot] acceleration must hold numbers", "True")),
    ],
)
def test_urdf_robot_mistakes_are_named(chain: Path, robot: dict, fragments: tuple) -> None:
    refused(urdf_scenario(chain, **robot), *fragments)


def test_a_urdf_task_with_one_joint_locked_still_loads(chain: Path) -> None:
    data = urdf_scenario(chain, locked_joints={"j2": 0.5})
    data["task"] = {**data["task"], "axes": "x"}
    data["initial"] = {"q": [0.3]}
    assert scenario_from_dict(data).robot.n_joints == 1


# 5. No wrong refusal, no misleading message --------------------------------------------------


def paper_arm(position_max_1: float, **task: Any) -> dict:
    """The paper's arm and Table 2's bounds with joint 1 in [0, position_max_1]."""
    half = float(np.pi / 2)
    return {
        "robot": {"link_lengths": [1.0, 1.0, 1.0, 1.0]},
        "bounds": {
            "position_min": [0.0, -half, -half, -half],
            "position_max": [position_max_1, half, half, half],
            "velocity": 4.0,
            "acceleration": 100.0,
        },
        "task": {"path": "circle", "center": [0.0, 2.0], "duration": 3.0, **task},
    }


@pytest.mark.parametrize("position_max_1", [0.1, 0.01, 1e-3])
@pytest.mark.parametrize(("radius", "start_angle"), [(0.5, 0.0), (1.0, 0.0), (0.5, -1.0)])
def test_a_reachable_start_inside_narrow_bounds_is_found(
    position_max_1: float, radius: float, start_angle: float
) -> None:
    data = paper_arm(position_max_1, radius=radius, start_angle=start_angle)
    loaded = scenario_from_dict(data)
    start = loaded.task.reference.evaluate(0.0)[0]
    np.testing.assert_allclose(loaded.robot.position(loaded.q0), start, atol=1e-10)
    assert loaded.bounds.position_min[0] <= loaded.q0[0] <= position_max_1


def test_the_narrow_paper_arm_runs() -> None:
    from predik.simulation import simulate

    loaded = scenario_from_dict(paper_arm(0.1, radius=0.5))
    result = simulate(loaded.make_controller(), loaded.initial_state(), duration=0.01)
    assert result.metrics["cycles"] == 10


@pytest.mark.parametrize("center", [[0.0, 3.0], [0.0, 3.5]])
def test_an_unreachable_start_gives_a_miss_above_the_tolerance(center: list) -> None:
    data = paper_arm(0.1, radius=0.2, start_angle=float(np.pi / 2), center=center)
    message = refused(data, "[initial] no configuration within the joint bounds reaches")
    miss, tolerance = (
        float(x) for x in re.findall(r"by ([\d.e+-]+) m \(tolerance ([\d.e+-]+)", message)[0]
    )
    assert miss > tolerance
    assert "give the initial configuration" in message


def test_the_start_search_accepts_the_start_tolerance() -> None:
    from predik import JointBounds, PlanarArm
    from predik.robots.initial import closest_configuration

    robot = PlanarArm([1.0, 1.0])
    bounds = JointBounds.symmetric([-3.0, -3.0], [3.0, 3.0], velocity=1.0)
    far = [2.0 + 1e-6, 0.0]  # just beyond the reach of the stretched arm
    with pytest.raises(WorkspaceError, match=r"misses it by 1e-06 m \(tolerance 1e-10 m\)"):
        closest_configuration(robot, far, bounds, tolerance=1e-10)
    q = closest_configuration(robot, far, bounds)  # default: the controllers' start tolerance
    assert np.linalg.norm(robot.position(q) - far) <= 1e-3


def test_the_pose_start_is_found_inside_narrow_bounds() -> None:
    pytest.importorskip("pinocchio")
    from predik.robots.pinocchio import PinocchioRobot

    panda = PinocchioRobot.from_model("panda")
    home = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    p0, R0 = panda.frame_pose(home)
    lower, upper = panda.bounds.position_min.copy(), panda.bounds.position_max.copy()
    lower[0], upper[0] = 0.3, 0.35  # joint 1 away from home's 0 and from mid-range
    data = {
        "robot": {"type": "urdf", "model": "panda"},
        "bounds": {"position_min": lower.tolist(), "position_max": upper.tolist()},
        "task": {
            "type": "pose",
            "path": "line",
            "start": p0.tolist(),
            "end": (p0 + np.array([0.0, 0.05, 0.0])).tolist(),
            "duration": 1.0,
            "orientation": R0.tolist(),
        },
    }
    loaded = scenario_from_dict(data)
    assert np.linalg.norm(loaded.task.error(loaded.q0, 0.0)) < 1e-9
    assert 0.3 <= loaded.q0[0] <= 0.35


POSE = {
    "type": "pose",
    "path": "line",
    "start": [0.3, 0.0, 0.5],
    "end": [0.3, 0.1, 0.5],
    "duration": 1.0,
}
DOWN = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]


@pytest.mark.parametrize(
    ("keys", "key", "fragment"),
    [
        ({"rpy": [True, 0.0, 0.0]}, "rpy", "True in [True, 0.0, 0.0]"),
        ({"rpy": "pi 0 0"}, "rpy", "'pi 0 0'"),
        ({"rpy": [3.1, 0.0, 0.0], "rpy_end": [3.1, 0.0, "0"]}, "rpy_end", "'0' in"),
        ({"orientation": [[1, 0, 0], [0, -1, 0], [0, 0, True]]}, "orientation", "True in"),
        ({"orientation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}, "orientation", "rotation matrix"),
        ({"orientation": DOWN, "orientation_end": [[1, 0], [0, 1]]}, "orientation_end", "(3, 3)"),
        ({"orientation": DOWN, "rpy": [3.1, 0.0, 0.0]}, "rpy", "gives both 'orientation'"),
    ],
)
def test_a_bad_orientation_of_a_pose_task_is_named(keys: dict, key: str, fragment: str) -> None:
    pytest.importorskip("pinocchio")
    data = {"robot": {"type": "urdf", "model": "panda"}, "task": {**POSE, **keys}}
    refused(data, "[task]", key, fragment)


@pytest.mark.parametrize(
    ("key", "value"), [("axes", "w"), ("axes", 3), ("axes", "xx"), ("rotation_axes", "xq")]
)
def test_a_pose_task_axis_selection_out_of_range_is_named(key: str, value: Any) -> None:
    pytest.importorskip("pinocchio")
    task = {**POSE, "rpy": [np.pi, 0.0, 0.0], key: value}
    data = {"robot": {"type": "urdf", "model": "panda"}, "task": task}
    refused(data, f"[task] {key} must be distinct letters of 'xyz'", repr(value))


def test_a_pose_task_with_both_selections_empty_is_refused() -> None:
    pytest.importorskip("pinocchio")
    task = {**POSE, "rpy": [np.pi, 0.0, 0.0], "axes": "", "rotation_axes": ""}
    data = {"robot": {"type": "urdf", "model": "panda"}, "task": task}
    refused(data, "[task] axes and rotation_axes must not both be empty")


# Files --------------------------------------------------------------------------------------

MINIMAL = (
    "[robot]\nlink_lengths = [1.0, 1.0, 1.0]\n"
    '[task]\npath = "line"\nstart = [2.0, 0.5]\nend = [1.5, 1.0]\nduration = 1.0\n'
)


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"", "is empty; a scenario needs a [robot] and a [task] table"),
        (b"# only a comment\n", "is empty"),
        (b"\x7fELF\x02\x01\x01\x00\xd0\x00", "is not UTF-8 text (byte 0xd0 at offset 8)"),
        (MINIMAL.encode()[:40], "cannot read scenario file"),
        (b"[robot\n", "cannot read scenario file"),
    ],
)
def test_a_file_that_is_no_scenario_is_named(tmp_path: Path, content: bytes, fragment: str) -> None:
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        load_scenario(path)


def test_a_file_with_a_byte_order_mark_loads(tmp_path: Path) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + MINIMAL.encode())
    assert load_scenario(path).robot.n_joints == 3


@pytest.mark.parametrize("name", ["folder", "folder.toml"])
def test_a_directory_is_named_as_one(tmp_path: Path, name: str) -> None:
    (tmp_path / name).mkdir()
    with pytest.raises(ScenarioError, match="is a directory, not a scenario file"):
        load_scenario(tmp_path / name)


def test_a_missing_file_still_says_it_does_not_exist(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "absent.toml")


# Nothing good is refused: every example file and every built-in runs -----------------------


@pytest.mark.parametrize("name", [*EXAMPLES, *builtin_scenarios()])
def test_every_example_and_builtin_runs_a_few_cycles(name: str | Path) -> None:
    result = CliRunner().invoke(main, ["run", str(name), "--duration", "0.01"])
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output


@pytest.mark.parametrize("path", EXAMPLES)
def test_every_example_builds_every_baseline(path: Path) -> None:
    loaded = load_scenario(path)
    for kind, order in (("local-qp", 1), ("local-qp", 2), ("pinv", 1)):
        loaded.make_controller(kind, order)


# Found by the fuzzer (tests/test_fuzz.py): one test per class of defect ---------------------


@pytest.mark.parametrize("side", ["min", "max"])
@pytest.mark.parametrize("value", [1e7, 1e20, 1e308])
def test_a_huge_finite_position_bound_is_refused(side: str, value: float) -> None:
    # 1e20 rad made every cycle fail (the mid-range q̄ swamps the QP) and exited 0.
    bound = -value if side == "min" else value
    refused(
        scenario("bounds", f"position_{side}", [0.0, bound, 0.0] if side == "max" else bound),
        f"[bounds] joint {2 if side == 'max' else 1}: position_{side} = {bound!r} is beyond ±1e+06",
        "inf for a joint without a position bound",
    )


def test_the_largest_finite_position_bound_loads() -> None:
    bounds = scenario_from_dict(scenario("bounds", "position_max", 1e6)).bounds
    assert bounds.position_max.tolist() == [1e6] * 3


@pytest.mark.parametrize(("section", "key"), [("controller", "range_reference"), ("initial", "q")])
@pytest.mark.parametrize("value", [1e7, -1e300])
def test_a_huge_joint_position_is_refused(section: str, key: str, value: float) -> None:
    # q̄ = 1e300 rad overflowed the range usage (inf in the metrics, exit 0).
    refused(
        scenario(section, key, [0.2, value, 0.1]),
        f"[{section}] {key} must be joint positions within ±1e+06",
        f"got {value!r} for joint 2",
    )


@pytest.mark.parametrize("basis", [[[0, 1e308, 0], [0, 0, 1e308]], [[0, 1e-300, 0], [0, 0, 1]]])
def test_a_circle_basis_of_huge_or_tiny_vectors_gives_its_directions(basis: list) -> None:
    from predik.tasks.paths import Circle

    # 1e308 entries overflowed the dot products of the orthonormalisation.
    circle = Circle([0.0, 0.0, 0.0], 1.0, basis=basis)
    np.testing.assert_allclose(circle.basis, [[0, 1, 0], [0, 0, 1]], atol=1e-15)


def test_a_position_range_of_the_smallest_float_gives_finite_metrics() -> None:
    # A range [0, 5e-324] (its half rounds to 0) divided the range usage by 0: inf in the
    # metrics of a run that exited 0. The joint is held, as by [q1, q1]: left out.
    from predik import simulate

    bounds = {"position_min": [0.0, -3.0, -3.0], "position_max": [5e-324, 3.0, 3.0]}
    loaded = scenario_from_dict(scenario(bounds=bounds))
    result = simulate(
        loaded.make_controller("predictive", 2),
        loaded.initial_state(2),
        0.005,
        range_reference=loaded.range_reference,
    )
    usage = result.metrics["range_usage"]
    assert np.isfinite([usage["rms"], usage["max"]]).all()


@pytest.mark.parametrize("name", ["n" * 300, "n" * 300 + ".toml"])
def test_a_scenario_name_too_long_for_a_file_is_named(name: str) -> None:
    # Path.exists raised OSError (ENAMETOOLONG): a traceback.
    with pytest.raises(ScenarioError, match="File name too long"):
        load_scenario(name)


@pytest.mark.parametrize("name", ["", "  "])
def test_an_empty_scenario_argument_says_none_was_given(name: str) -> None:
    # "" read as the folder "." ("'.' is a directory").
    with pytest.raises(ScenarioError, match=r"no scenario given .*give a built-in name"):
        load_scenario(name)


def test_an_endless_scenario_file_is_refused() -> None:
    # /dev/zero was read until the memory ran out.
    with pytest.raises(ScenarioError, match="is larger than 16 MB"):
        load_scenario("/dev/zero")


@pytest.mark.parametrize("option", ["--json", "--log", "--plots"])
def test_an_output_name_too_long_for_a_file_is_a_usage_error(tmp_path: Path, option: str) -> None:
    # Path.is_dir / exists raised OSError (ENAMETOOLONG): a traceback after the option check.
    path = str(tmp_path / ("n" * 300))
    result = CliRunner().invoke(main, ["run", "paper-planar4", "--duration", "0.005", option, path])
    assert result.exit_code == 2, result.output
    assert "cannot use this path (File name too long); give another" in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)


@pytest.mark.parametrize(
    ("section", "key", "value", "shown"),
    [
        ("robot", "link_lengths", [1.0, 1e308, 1.0], "link_lengths must lie within ±1e+06 m"),
        ("task", "start", [-1e308, 0.5], "start must lie within ±1e+06 m, got -1e+308"),
        ("task", "end", [1.5, 1e7], "end must lie within ±1e+06 m, got 10000000.0"),
    ],
)
def test_a_huge_length_or_coordinate_is_refused(
    section: str, key: str, value: Any, shown: str
) -> None:
    # 1e308 overflowed the reach or the path's length (a RuntimeWarning, then inf).
    refused(scenario(section, key, value), f"[{section}] {shown}")


@pytest.mark.parametrize(
    ("key", "value", "shown"),
    [
        ("center", [0.0, 1e308], "center must lie within ±1e+06 m"),
        ("radius", 1.5e299, "radius must lie within ±1e+06 m"),
        ("turns", 1e308, "turns must lie within ±1e+06 turns"),
        ("start_angle", -1e308, "start_angle must lie within ±1e+06 rad"),
    ],
)
def test_a_huge_circle_is_refused(key: str, value: Any, shown: str) -> None:
    refused(scenario("task", key, value, task=CIRCLE), f"[task] {shown}")


def test_huge_waypoints_are_refused() -> None:
    task = {**WAYPOINTS, "points": [[2.0, 0.5], [1e308, 1.0]]}
    refused(scenario(task=task), "[task] points must lie within ±1e+06 m", "at index (1, 0)")


@pytest.mark.parametrize("timing", ["trapezoidal", "quintic"])
@pytest.mark.parametrize("duration", [1e12, 1e200, 1e308])
def test_a_task_longer_than_31_years_is_refused(timing: str, duration: float) -> None:
    # 1e200 s overflowed t² (trapezoidal: a RuntimeWarning; quintic: an OverflowError, a
    # traceback even outside the tests).
    task = {**LINE, "timing": timing, "duration": duration}
    refused(
        scenario(task=task), f"[task] duration must be at most 1e+09 s (31 years), got {duration!r}"
    )


@pytest.mark.parametrize("value", [5e-324, 1e-310])
def test_an_acceleration_time_too_short_to_divide_by_is_refused(value: float) -> None:
    # 1 / t_a overflowed to inf, then 0·inf made NaN progress.
    refused(
        scenario("task", "acceleration_time", value),
        f"[task] acceleration_time = {value!r} s is too short",
        "give at least 1e-300 s",
    )


def test_a_sample_time_longer_than_31_years_is_refused() -> None:
    # 705 T of Table 1 overflowed at T = 1e308.
    refused(
        scenario("controller", "sample_time", 1e308),
        "[controller] sample_time must be at most 1e+09 s (31 years), got 1e+308",
    )


@pytest.mark.parametrize(
    ("grid", "shown"),
    [
        ({"n_control": 4, "factor": 1e308}, "factor = 1e+308 with n_control = 4: the last step"),
        (
            {"n_control": 3, "n_prediction": 10, "prediction_horizon": 1e308},
            "prediction_horizon must be at most 1e+09 s",
        ),
        (
            {
                "n_control": 3,
                "n_prediction": 10,
                "prediction_horizon": 0.1,
                "control_horizon": 1e308,
            },
            "control_horizon must be at most 1e+09 s",
        ),
        (
            {"control_ends": [0.001, 1e308], "prediction_times": [0.001, 1e308]},
            "control_ends must be at most 1e+09 s (31 years), got 1e+308 at index (1,)",
        ),
        ({"n_control": 2**40, "factor": 2.0}, "n_control must be at most 200"),
        (
            {"n_control": 3, "n_prediction": 2**31, "prediction_horizon": 1.0},
            "n_prediction must be at most 1000",
        ),
        (
            {"control_ends": [0.001 * (i + 1) for i in range(201)], "prediction_times": [0.3]},
            "the number of control_ends must be at most 200",
        ),
    ],
)
def test_a_grid_of_huge_times_or_counts_is_refused(grid: dict, shown: str) -> None:
    # Overflows (factor**i, r**count: an OverflowError), 8 TiB allocated for 2**40 steps, or a
    # QP so large that each cycle takes minutes.
    refused(scenario("controller", "grid", grid), f"[controller.grid] {shown}")


@pytest.mark.parametrize(
    ("setting", "value", "shown"),
    [
        ("iter_limit", 0, "must be at least 1 (the iterations a solve may take), got 0"),
        ("iter_limit", -5, "must be at least 1"),
        ("iter_limit", 2**40, "must be an integer in [-2147483648, 2147483647] (a C int)"),
        ("cycle_tol", 2**63 - 1, "must be an integer in [-2147483648, 2147483647]"),
    ],
)
def test_a_solver_setting_that_solves_nothing_is_refused(
    setting: str, value: int, shown: str
) -> None:
    # iter_limit = 0 (or 2**40, wrapped round to 0 by the C int) failed every cycle: exit 0
    # with every cycle a FAULT and the arm held still.
    data = scenario("controller", "solver_settings", {setting: value})
    refused(data, f"[controller] solver_settings.{setting} of the QP solver 'daqp' {shown}")


def test_a_run_too_long_for_the_memory_is_named_in_short_numbers() -> None:
    # A sample time of 1e-300 s printed a cycle count of 300 digits, and "at most about 0 s".
    from predik import simulate

    loaded = scenario_from_dict(scenario("controller", "sample_time", 1e-300))
    with pytest.raises(InvalidInputError) as caught:
        simulate(loaded.make_controller("predictive", 2), loaded.initial_state(2))
    message = str(caught.value)
    assert message.startswith("a run of 1e+300 cycles (1 s at 1e+300 Hz) needs 2.37e+293 GiB")
    assert re.search(r"at most about \d\.\d+e-\d+ s here", message), message


@pytest.mark.robots
@pytest.mark.parametrize("entry", [1.5, -2.220446049250313e292, 1.7976931348623157e308])
def test_an_orientation_entry_outside_minus_one_one_is_refused(entry: float) -> None:
    pytest.importorskip("pinocchio")
    # 1e308 overflowed R Rᵀ (a RuntimeWarning) before the rotation check could name it.
    orientation = [row[:] for row in DOWN]
    orientation[2][0] = entry
    data = {
        "robot": {"type": "urdf", "model": "panda"},
        "task": {**POSE, "orientation": orientation},
    }
    refused(
        data,
        "[task] orientation must be a rotation matrix",
        f"an entry of magnitude {abs(entry):g} lies outside [-1, 1]",
    )


@pytest.mark.robots
@pytest.mark.parametrize(
    ("urdf", "shown"),
    [
        ("n" * 300 + ".urdf", "cannot be read: File name too long"),
        ("/dev/null", "urdf '/dev/null' is not a file (a folder or a device)"),
        ("/", "urdf '/' is not a file"),
        ("", "[robot] (type 'urdf') urdf must name a URDF file, got ''"),
    ],
)
def test_a_urdf_path_that_is_no_file_is_named(tmp_path: Path, urdf: str, shown: str) -> None:
    pytest.importorskip("pinocchio")
    # A name too long for the file system raised OSError from Path.is_file (a traceback);
    # /dev/null "did not exist"; "" read as the scenario file's folder.
    data = urdf_scenario(Path(urdf))
    data["robot"]["urdf"] = urdf
    data["robot"]["base_dir"] = str(tmp_path)
    refused(data, shown)


def test_relinearize_beyond_a_hundred_passes_is_refused() -> None:
    # 14089060 extra passes per cycle ran for hours (a hang of `predik run`).
    refused(
        scenario("controller", "relinearize", 14089060),
        "[controller] relinearize must be at most 100",
        "got 14089060",
    )
    assert (
        scenario_from_dict(scenario("controller", "relinearize", 100)).predictive.relinearize == 100
    )
