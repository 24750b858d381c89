"""Meta-tests that keep the public API honest: complete, documented, no ``**kwargs`` sinks,
and ``import predik`` without Pinocchio."""

from __future__ import annotations

import inspect
import json
import re
import subprocess
import sys
import textwrap
from importlib.util import find_spec

import pytest

import predik
from predik.exceptions import InvalidInputError, PredikError, RobotModelError

HAS_PINOCCHIO = find_spec("pinocchio") is not None
LAZY = ("PinkController", "PinocchioRobot")  # the [robots] extra, imported on first access


def public_objects() -> list[tuple[str, object]]:
    return [(name, getattr(predik, name)) for name in predik.__all__ if not name.startswith("_")]


def run_python(code: str) -> dict[str, object]:
    """Run ``code`` in a fresh interpreter; it prints one JSON object, returned here."""
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def documented_parameters(obj: object) -> tuple[list[str], str]:
    """The parameters a caller passes, and the docstring that must describe them."""
    if inspect.isclass(obj):
        target = obj.__init__  # type: ignore[misc]
        doc = inspect.getdoc(obj) or ""
    else:
        target = obj
        doc = inspect.getdoc(obj) or ""
    try:
        signature = inspect.signature(target)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return [], doc
    names = [
        p.name
        for p in signature.parameters.values()
        if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    return names, doc


@pytest.mark.parametrize(("name", "obj"), public_objects())
def test_public_object_has_a_docstring(name: str, obj: object) -> None:
    if isinstance(obj, str):  # __version__
        return
    assert (inspect.getdoc(obj) or "").strip(), f"{name} has no docstring"


@pytest.mark.parametrize(("name", "obj"), public_objects())
def test_every_public_parameter_is_documented(name: str, obj: object) -> None:
    if not callable(obj) or (inspect.isclass(obj) and issubclass(obj, BaseException)):
        return
    names, doc = documented_parameters(obj)
    missing = [p for p in names if not re.search(rf"\b{re.escape(p)}\b", doc)]
    assert not missing, f"{name}: parameters {missing} are not described in its docstring"


@pytest.mark.parametrize(("name", "obj"), public_objects())
def test_no_kwargs_sink(name: str, obj: object) -> None:
    if not callable(obj) or (isinstance(obj, type) and issubclass(obj, BaseException)):
        return
    if inspect.isclass(obj) and (
        obj.__init__ is object.__init__ or issubclass(obj, int) or getattr(obj, "_is_protocol", 0)
    ):
        return  # no constructor of its own (abstract bases, enums, protocols)
    target = obj.__init__ if inspect.isclass(obj) else obj  # type: ignore[misc]
    try:
        signature = inspect.signature(target)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return
    kinds = {p.kind for p in signature.parameters.values()}
    assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{name} takes **kwargs"


# --- the names users need, importable from predik -----------------------------------------

README_NAMES = (  # README's "Use it from Python", examples/, and the baselines and their tuning
    "get_builtin",
    "load_scenario",
    "builtin_scenarios",
    "simulate",
    "PlanarArm",
    "JointBounds",
    "CartesianReference",
    "Line",
    "Circle",
    "Quintic",
    "Trapezoidal",
    "PositionTask",
    "PoseTask",
    "FixedOrientation",
    "SlerpOrientation",
    "PredictiveConfig",
    "PredictiveController",
    "LocalQPConfig",
    "LocalQPController",
    "PseudoInverseConfig",
    "PseudoInverseController",
    "StepResult",
    "Level",
    "TimeGrid",
    "QuadraticProgram",
    "closest_configuration",
    "RobotModelError",
)


@pytest.mark.parametrize("name", README_NAMES)
def test_the_names_users_need_are_public(name: str) -> None:
    assert name in predik.__all__
    assert getattr(predik, name) is not None


def test_all_is_sorted_without_duplicates_and_every_name_resolves() -> None:
    core = [name for name in predik.__all__ if name not in LAZY]
    assert core == sorted(core)
    assert len(set(predik.__all__)) == len(predik.__all__)
    for name in predik.__all__:
        assert hasattr(predik, name), name


def test_dir_lists_every_public_name_the_lazy_ones_too() -> None:
    assert set(predik.__all__) | set(LAZY) <= set(dir(predik))


def test_an_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="module 'predik' has no attribute 'NoSuchThing'"):
        predik.NoSuchThing  # noqa: B018


@pytest.mark.parametrize(
    ("package", "names"),
    [
        ("controllers", ("LocalQPController", "PseudoInverseController", "PinkController")),
        ("robots", ("PlanarArm", "closest_configuration", "PinocchioRobot")),
        ("tasks", ("PoseTask", "PositionTask", "FixedOrientation")),
        ("scenarios", ("load_scenario", "get_builtin", "Scenario")),
    ],
)
def test_sub_packages_export_what_predik_exports(package: str, names: tuple[str, ...]) -> None:
    module = getattr(predik, package)
    for name in names:
        if name in LAZY and not HAS_PINOCCHIO:
            continue
        assert name in module.__all__, f"predik.{package}.__all__ lacks {name}"
        if name in predik.__all__:
            assert getattr(module, name) is getattr(predik, name)


# --- Pinocchio is imported on first access only -------------------------------------------


def test_import_predik_does_not_import_pinocchio() -> None:
    found = run_python(
        """
        import json, sys
        import predik
        import predik.controllers, predik.robots, predik.scenarios, predik.tasks
        scenario = predik.get_builtin("paper-planar4")
        names = dir(predik)
        print(json.dumps({
            "loaded": sorted(
                m for m in ("pinocchio", "pink", "mujoco", "mink") if m in sys.modules
            ),
            "listed": [n for n in ("PinocchioRobot", "PinkController") if n in names],
            "kinds": list(predik.scenarios.controller_kinds()),
        }))
        """
    )
    assert found["loaded"] == []
    assert found["listed"] == ["PinocchioRobot", "PinkController"]
    expected = ["predictive", "predictive-ignoring-obstacles", "local-qp", "pinv"]
    expected += ["pink", "mink"] if HAS_PINOCCHIO else []
    assert found["kinds"] == expected


@pytest.mark.robots
def test_lazy_names_import_on_first_access() -> None:
    pytest.importorskip("pinocchio")
    found = run_python(
        """
        import json, sys
        import predik
        before = "pinocchio" in sys.modules
        from predik import PinocchioRobot
        from predik.robots.pinocchio import PinocchioRobot as direct
        from predik.controllers.pink_ik import PinkController
        print(json.dumps({
            "before": before,
            "after": "pinocchio" in sys.modules,
            "same": PinocchioRobot is direct and predik.PinkController is PinkController,
            "all": all(n in predik.__all__ for n in ("PinocchioRobot", "PinkController")),
        }))
        """
    )
    assert found == {"before": False, "after": True, "same": True, "all": True}


@pytest.mark.robots
def test_the_robots_extra_entries_are_imported_on_first_use() -> None:
    """A TOML URDF robot, a pose task and the pink kind work from a fresh ``import predik``."""
    pytest.importorskip("pinocchio")
    found = run_python(
        """
        import json
        import predik
        from predik.scenarios.scenario import peer_baselines
        home = [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966,
                0.7853981633974483]
        scenario = predik.scenarios.scenario_from_dict({
            "robot": {"type": "urdf", "model": "panda"},
            "task": {"type": "pose", "path": "line", "start": [0.306891, 0.0, 0.486882],
                     "end": [0.306891, 0.05, 0.486882], "duration": 0.2,
                     "rpy": [3.141592653589793, 0.0, 0.0]},
            "initial": {"q": home},
        })
        planar = predik.get_builtin("paper-planar4")
        print(json.dumps({
            "robot": type(scenario.robot).__name__,
            "task": type(scenario.task).__name__,
            "peers": [list(p) for p in peer_baselines(scenario)],
            "planar_peers": [list(p) for p in peer_baselines(planar)],
        }))
        """
    )
    assert found["robot"] == "PinocchioRobot"
    assert found["task"] == "_PoseTaskWithStart"
    mink = find_spec("mink") is not None and find_spec("mujoco") is not None
    assert found["peers"] == [["pink", 1]] + ([["mink", 1]] if mink else [])
    assert found["planar_peers"] == []


def test_without_pinocchio_the_core_works_and_the_extra_is_named() -> None:
    """Pinocchio made unimportable (``sys.modules["pinocchio"] = None``): a core install."""
    found = run_python(
        """
        import json, sys
        sys.modules["pinocchio"] = None
        import predik
        from predik import *  # noqa: F403
        from predik.exceptions import ScenarioError
        messages = {}
        for name in ("PinocchioRobot", "PinkController"):
            try:
                getattr(predik, name)
            except ImportError as error:
                messages[name] = str(error)
        try:
            predik.get_builtin("panda-circle")
        except ScenarioError as error:
            messages["panda-circle"] = str(error)
        try:
            predik.get_builtin("paper-planar4").make_controller("pink")
        except ScenarioError as error:
            messages["pink"] = str(error)
        for section, kind in (("robot", "urdf"), ("task", "pose")):
            data = {"robot": {"link_lengths": [1.0, 1.0]}, "task": {}}
            data[section] = {"type": kind}
            try:
                predik.scenarios.scenario_from_dict(data)
            except ScenarioError as error:
                messages[kind] = str(error)
        print(json.dumps({
            "lazy_in_all": [n for n in ("PinocchioRobot", "PinkController") if n in predik.__all__],
            "builtins": sorted(predik.builtin_scenarios()),
            "kinds": list(predik.scenarios.controller_kinds()),
            "messages": messages,
        }))
        """
    )
    assert found["lazy_in_all"] == []
    obstacles = ["planar4-crossing", "planar4-obstacle"] if find_spec("coal") else []
    assert found["builtins"] == ["paper-planar4", *obstacles]  # coal, not Pinocchio
    assert found["kinds"] == ["predictive", "predictive-ignoring-obstacles", "local-qp", "pinv"]
    messages = found["messages"]
    assert isinstance(messages, dict)
    for name in ("PinocchioRobot", "PinkController"):
        assert messages[name] == (
            f'{name} needs Pinocchio, the [robots] extra: pip install "predik[robots]"'
        )
    assert messages["panda-circle"] == (
        "scenario 'panda-circle' needs the [robots] extra: pip install \"predik[robots]\""
    )
    for kind, what in (("pink", "controller"), ("urdf", "robot type"), ("pose", "task type")):
        assert messages[kind] == (
            f'{what} {kind!r} needs Pinocchio, the [robots] extra: pip install "predik[robots]"'
        )


# --- the scenario registries: literal tables, users' entries beside them --------------------


@pytest.mark.parametrize(
    "module",
    [
        "predik.scenarios.baselines",
        "predik.scenarios.builtin",
        "predik.scenarios.lazy",
        "predik.scenarios.loader",
        "predik.scenarios.scenario",
        pytest.param("predik.scenarios.robots", marks=pytest.mark.robots),
    ],
)
def test_every_scenarios_module_imports_alone(module: str) -> None:
    """No import cycle: each module imports first in a fresh interpreter."""
    if module.endswith(".robots"):
        pytest.importorskip("pinocchio")
    found = run_python(f"import json, {module}; print(json.dumps({{'ok': True}}))")
    assert found == {"ok": True}


def test_predik_entries_are_tables_and_registering_touches_only_the_users_own(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from predik.scenarios import loader, scenario

    assert list(scenario._CONTROLLERS) == [
        "predictive",
        "predictive-ignoring-obstacles",
        "local-qp",
        "pinv",
        "pink",
        "mink",
    ]
    assert list(scenario._PEERS) == ["pink", "mink"]
    assert list(loader._ROBOT_TYPES) == ["planar", "urdf"]
    assert list(loader._TASK_TYPES) == ["position", "pose"]
    for module, name in (
        (scenario, "_REGISTERED_CONTROLLERS"),
        (scenario, "_REGISTERED_PEERS"),
        (loader, "_REGISTERED_ROBOT_TYPES"),
        (loader, "_REGISTERED_TASK_TYPES"),
    ):
        assert getattr(module, name) == {}, f"{name} must hold users' entries only"
        monkeypatch.setattr(module, name, {})

    paper = predik.get_builtin("paper-planar4")
    predik.scenarios.register_controller("mine", lambda s, order: s.make_controller("pinv"))
    predik.scenarios.register_peer_baseline("mine", 1, lambda s: True)
    assert predik.scenarios.controller_kinds()[-1] == "mine"
    assert predik.scenarios.peer_baselines(paper)[-1] == ("mine", 1)
    assert type(paper.make_controller("mine")).__name__ == "PseudoInverseController"
    predik.scenarios.register_controller("pinv", lambda s, order: s.make_controller("local-qp"))
    assert predik.scenarios.controller_kinds().count("pinv") == 1
    assert type(paper.make_controller("pinv")).__name__ == "LocalQPController"

    predik.scenarios.register_robot_type("twin", lambda table: (predik.PlanarArm([1.0] * 4), None))
    predik.scenarios.register_task_type("same", lambda table, robot: paper.task)
    built = predik.scenarios.scenario_from_dict(
        {"robot": {"type": "twin"}, "task": {"type": "same"}, "initial": {"q": paper.q0.tolist()}}
    )
    assert built.task is paper.task


# --- RobotModelError ------------------------------------------------------------------------


def test_robot_model_error_is_a_predik_input_error() -> None:
    assert issubclass(RobotModelError, InvalidInputError)
    assert issubclass(RobotModelError, PredikError)
    assert predik.RobotModelError is RobotModelError


@pytest.mark.robots
def test_robot_model_error_is_importable_from_the_pinocchio_module_too(tmp_path) -> None:
    pytest.importorskip("pinocchio")
    from predik.robots import pinocchio

    assert pinocchio.RobotModelError is RobotModelError
    missing = tmp_path / "missing.urdf"
    with pytest.raises(PredikError, match="does not exist"):
        pinocchio.PinocchioRobot(missing, "tool0")
