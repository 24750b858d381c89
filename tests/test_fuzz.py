"""A fuzzer over scenario files and command-line options (issue 12, "Hostile input, round 2").

Mutants of every file in examples/scenarios (which holds a TOML form of every built-in, see
tests/test_examples.py) go through ``predik run FILE --duration 0.005 --json PATH`` in-process:

- on the parsed tables, after grafting in valid structures the files lack (the other grid
  forms, paths and timing laws, ``[options.*]`` and ``solver_settings`` tables): keys deleted,
  misspelt, added (unknown, or of another section),
  values replaced by one of the wrong type (bool, string, list, table, nested lists), NaN,
  ±inf, huge (1e308), negative, zero, tiny, by another key's value; arrays truncated or
  extended; whole sections deleted; then written back by the small TOML writer below;
- on the bytes: the file truncated at a random byte, stray bytes inserted (invalid UTF-8 and
  NUL among them), a line duplicated (a duplicate key or table: a TOML error) or deleted.

Random options of ``predik run`` (``--controller``, ``--order``, ``--duration``, ``--json``,
``--plots``, ``--log``, good and bad paths) on the built-ins, and a few ``predik compare``
runs, are checked the same way.

Asserted for every mutant: the exit code is 0, 1 (a clean ``Error: …`` message) or 2 (a
usage error), never a traceback (no exception other than SystemExit escapes the command); an
exit 0 wrote metrics of the schema's keys whose every number is finite (timing statistics may
be NaN only for 0 cycles, ``range_usage`` only when no joint has a finite position range to move
in, as METRICS_SCHEMA documents).

A command that runs longer than :data:`TIMEOUT` fails as a hang (SIGALRM).

The default run is derandomised and small (about 15 s); the ``slow`` test adds 250 other
mutants of the tables per file. Set ``PREDIK_FUZZ_EXAMPLES`` (examples per test) and
``PREDIK_FUZZ_SEED`` to sweep further, e.g.
``PREDIK_FUZZ_EXAMPLES=2000 PREDIK_FUZZ_SEED=1 pytest tests/test_fuzz.py`` (hypothesis stops
each test at its first failure and shrinks it); ``PREDIK_FUZZ_REPORT=1`` prints the exit codes
per test. The regression tests of the defects the sweeps found are in
tests/test_scenario_values.py ("Found by the fuzzer").
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import re
import signal
import sys
import warnings
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner, Result
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from predik.cli.main import main
from predik.scenarios import load_scenario, loader
from predik.simulation.metrics import HELD_RANGE, METRICS_SCHEMA

with warnings.catch_warnings():
    # Imported by hypothesis's pytest plugin to report a failing example; its import of libcst
    # warns (a DeprecationWarning of mypy_extensions) and filterwarnings = error would turn that
    # into an INTERNALERROR that hides the report. Imported here, without the warning.
    warnings.simplefilter("ignore")
    with contextlib.suppress(ImportError):  # libcst is not installed: nothing to import
        import hypothesis.extra._patching  # noqa: F401

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

HAS_PINOCCHIO = find_spec("pinocchio") is not None
SCENARIOS = Path(__file__).parents[1] / "examples" / "scenarios"
FILES = sorted(SCENARIOS.glob("*.toml"))
DURATION = "0.005"  # [s]: 5 cycles at the files' 1 ms
TIMEOUT = 30.0  # [s] per command: a mutant that runs longer is a defect (a hang)

EXAMPLES = int(os.environ.get("PREDIK_FUZZ_EXAMPLES", "0"))
SEED = os.environ.get("PREDIK_FUZZ_SEED")


def fuzz_settings(default_examples: int) -> Any:
    """The project's settings style: derandomised, no deadline, slow examples tolerated.

    ``PREDIK_FUZZ_EXAMPLES`` replaces ``default_examples``; ``PREDIK_FUZZ_SEED`` replaces the
    derandomised examples by those of a seed (a sweep looks beyond the default examples).
    """

    def apply(test: Any) -> Any:
        configured = settings(
            derandomize=SEED is None,
            max_examples=EXAMPLES or default_examples,
            deadline=None,
            database=None,
            suppress_health_check=[
                HealthCheck.too_slow,
                HealthCheck.data_too_large,
                HealthCheck.filter_too_much,
            ],
        )(test)
        return configured if SEED is None else seed(int(SEED))(configured)

    return apply


def _needs_robots(path: Path) -> bool:
    """Whether the scenario file describes a URDF robot (Pinocchio, the [robots] extra)."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return data.get("robot", {}).get("type") == "urdf"


ROBOTS = [pytest.mark.robots, pytest.mark.skipif(not HAS_PINOCCHIO, reason="needs Pinocchio")]
FILE_PARAMS = [
    pytest.param(path, id=path.stem, marks=ROBOTS if _needs_robots(path) else ()) for path in FILES
]
BUILTINS = [
    pytest.param("paper-planar4", id="paper-planar4"),
    pytest.param("panda-circle", id="panda-circle", marks=ROBOTS),
    pytest.param("ur5-line", id="ur5-line", marks=ROBOTS),
]

EXIT_CODES: dict[str, Counter[int]] = {}  # per test id: the exit codes seen (for the report)


# --- a small TOML writer, for the value types the mutants hold --------------------------------


def _string(value: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for char in value:
        if char in '"\\':
            out.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _value(value: Any) -> str:
    """A TOML value: bool, int, float (nan, ±inf too), str, list or inline table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_string(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML for {value!r}")


def dumps(data: dict[str, Any], prefix: tuple[str, ...] = ()) -> str:
    """A TOML document of ``data``: its plain keys, then a ``[table]`` per nested table."""
    lines = [f"{_string(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if isinstance(table, dict):
            name = (*prefix, key)
            lines.append("\n[" + ".".join(_string(part) for part in name) + "]")
            lines.append(dumps(table, name))
    return "\n".join(lines)


def test_the_writer_round_trips_every_file() -> None:
    for path in FILES:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        assert tomllib.loads(dumps(data)) == data
    odd = {"a": [float("nan")], "b": {"c d": {"e": [[1, "x\n\x00"], {"f": -math.inf}]}}}
    again = tomllib.loads(dumps(odd))
    assert math.isnan(again["a"][0])
    assert again["b"] == odd["b"]


# --- mutations --------------------------------------------------------------------------------

Node = tuple[Any, ...]  # a path of keys and list indices into the tables

SPECIAL_FLOATS = [
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1.7976931348623157e308,
    0.0,
    -0.0,
    1e-300,
    5e-324,
    -1e-300,
    -1.0,
    1e-9,
    1e9,
    0.5,
]
SPECIAL_INTS = [0, -1, 1, 2, 3, 4, 10**6, 2**31, 2**63 - 1, -(2**63)]
WORDS = [
    "",
    " ",
    "nan",
    "inf",
    "1.0",
    "true",
    "daqp",
    "osqp",
    "hold",
    "zero",
    "quintic",
    "trapezoidal",
    "circle",
    "line",
    "waypoints",
    "planar",
    "urdf",
    "pose",
    "position",
    "panda",
    "ur5",
    "table1",
    "doubling",
    "joint-range",
    "minimum-effort",
    "x",
    "xy",
    "xz",
    "xyz",
    "xx",
    "zyx",
    "w",
    "tool0",
    "panda_joint1",
    "../nowhere.urdf",
    "/dev/null",
    "/",
    "é✓",
    "n" * 300,  # longer than a file name may be
]
# Keys of other sections and forms, and near-misses: a key valid elsewhere must be refused here.
KEYS = sorted(
    {
        *loader.SECTIONS,
        *loader._CONTROLLER_KEYS,
        *loader._TIMING_KEYS,
        # the [robot] and [task] keys of the URDF and pose types (their module needs Pinocchio)
        *("model", "urdf", "end_effector", "locked_joints", "acceleration", "jerk", "base_dir"),
        *("axes", "rotation_axes", "orientation", "rpy", "orientation_end", "rpy_end"),
        "type",
        "link_lengths",
        "velocity",
        "position_min",
        "velocity_max",
        "jerk_min",
        "path",
        "center",
        "radius",
        "start",
        "end",
        "points",
        "basis",
        "turns",
        "start_angle",
        "q",
        "n_control",
        "factor",
        "step_starts",
        "control_ends",
        "prediction_times",
        "n_prediction",
        "prediction_horizon",
        "control_horizon",
        "range_gain",
        "range_damping",
        "centering_gain",
        "rcond",
        "primal_tol",
        "iter_limit",
        "local-qp",
        "pinv",
        "",
        "Q",
    }
)

scalars = st.one_of(
    st.booleans(),
    st.sampled_from(WORDS),
    st.text(max_size=6),
    st.sampled_from(SPECIAL_FLOATS),
    st.sampled_from(SPECIAL_INTS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(KEYS), inner, max_size=3)
    ),
    max_leaves=8,
)


def nodes(data: Any, prefix: Node = ()) -> Iterator[Node]:
    """Every path below ``data``: the keys of tables and the indices of lists, depth first."""
    items: Any = ()
    if isinstance(data, dict):
        items = data.items()
    elif isinstance(data, list):
        items = enumerate(data)
    for key, value in items:
        yield (*prefix, key)
        yield from nodes(value, (*prefix, key))


def _at(data: Any, path: Node) -> Any:
    for key in path:
        data = data[key]
    return data


def misspell(draw: Any, key: str) -> str:
    """``key`` with a letter dropped, doubled, swapped, its case changed, or a suffix."""
    how = draw(st.sampled_from(["drop", "double", "swap", "upper", "suffix", "dash"]))
    i = draw(st.integers(0, max(len(key) - 1, 0)))
    if not key or how == "suffix":
        return key + draw(st.sampled_from(["s", "_", "2", " ", "_max"]))
    if how == "drop":
        return key[:i] + key[i + 1 :] or "_"
    if how == "double":
        return key[: i + 1] + key[i:]
    if how == "swap" and len(key) > 1:
        i = min(i, len(key) - 2)
        return key[:i] + key[i + 1] + key[i] + key[i + 2 :]
    if how == "dash":
        return key.replace("_", "-") if "_" in key else key.replace("-", "_") + "_"
    return key.upper()


def related(draw: Any, original: Any) -> Any:
    """A value derived from ``original``: scaled, negated, zeroed, wrapped, or one entry hit."""
    if isinstance(original, bool):
        return draw(st.sampled_from([not original, int(original), str(original).lower()]))
    if isinstance(original, int | float):
        factor = draw(st.sampled_from([-1.0, 0.0, 1e-300, 1e-9, 1e-3, 10.0, 1e6, 1e300, 1e308]))
        return draw(st.sampled_from([original * factor, [original], {"value": original}]))
    if isinstance(original, str):
        return draw(st.sampled_from([[original], original * 2, original[:-1], original.upper()]))
    if isinstance(original, list):
        how = draw(st.sampled_from(["truncate", "extend", "empty", "nest", "entry", "flatten"]))
        if how == "truncate":
            return original[: draw(st.integers(0, max(len(original) - 1, 0)))]
        if how == "extend":
            extra = original[-1:] if original and draw(st.booleans()) else [draw(scalars)]
            return original + extra * draw(st.integers(1, 3))
        if how == "empty":
            return []
        if how == "nest":
            return [original]
        if how == "flatten":
            return [x for item in original for x in (item if isinstance(item, list) else [item])]
        if original:
            changed = list(original)
            i = draw(st.integers(0, len(changed) - 1))
            changed[i] = draw(st.one_of(scalars, st.just(related(draw, changed[i]))))
            return changed
        return [draw(scalars)]
    return draw(values)


# Valid structures the example files do not hold, grafted in before the mutations hit them:
# the other grid forms, paths, timing laws, the tables of [options] and solver_settings.
GRAFTS: list[tuple[Node, Any]] = [
    (("controller", "grid"), {"n_control": 4, "factor": 8.0}),
    (("controller", "grid"), {"step_starts": [0.0, 0.001, 0.002], "prediction_times": [0.001]}),
    (("controller", "grid"), {"control_ends": [0.001, 0.002], "prediction_times": [0.002, 0.004]}),
    (("controller", "grid"), {"n_control": 3, "n_prediction": 10, "prediction_horizon": 0.1}),
    (("controller", "grid"), "doubling"),
    (("controller", "tail"), "hold"),
    (("controller", "cost"), "minimum-effort"),
    (("controller", "order"), 1),
    (("controller", "order"), 3),
    (("controller", "relinearize"), 1),
    (("controller", "rate_limit"), True),
    (("controller", "range_weight"), [1.0, 2.0, 3.0, 4.0]),
    (("controller", "solver_settings"), {"primal_tol": 1e-6, "iter_limit": 1000}),
    (("controller", "solver_settings"), {"w_soft": 10.0, "rho_soft": 1e-3}),
    (("controller", "task_penalty"), 1e4),
    (("controller", "start_tolerance"), 1e-3),
    (("options",), {"local-qp": {"range_gain": 1.0, "range_damping": 2.0, "rate_limit": True}}),
    (("options",), {"pinv": {"centering_gain": 10.0, "rcond": 1e-6}}),
    (("options",), {"local-qp": {"input_weight": 1e-3, "sample_time": 0.001, "solver": "daqp"}}),
    (("bounds", "jerk"), 5000.0),
    (("bounds", "velocity_min"), -4.0),
    (("bounds", "acceleration_max"), 100.0),
    (("task", "timing"), "quintic"),
    (("task", "axes"), "xy"),
    (("task", "rotation_axes"), "z"),
    (("task", "rpy"), [3.141592653589793, 0.0, 0.0]),
    (("task", "rpy_end"), [3.141592653589793, 0.0, 0.5]),
    (("robot", "locked_joints"), {"panda_finger_joint1": 0.01}),
    (("robot", "acceleration"), 10.0),
    (("robot", "jerk"), [5000.0] * 7),
]
# Whole paths: the keys of the file's path are removed first.
PATH_GRAFTS: list[dict[str, Any]] = [
    {"path": "line", "start": [1.0, 2.0], "end": [0.5, 2.2]},
    {"path": "waypoints", "points": [[1.0, 2.0], [0.8, 2.1], [0.5, 2.0]]},
    {"path": "circle", "center": [0.0, 2.0], "radius": 0.5},
]
PATH_KEYS = ("path", "center", "radius", "start_angle", "turns", "basis", "start", "end", "points")

OPERATIONS = ["delete", "misspell", "replace", "related", "add", "move", "section"]


def graft(draw: Any, data: dict[str, Any]) -> str:
    """Put a valid structure into ``data`` (a grid form, a path, an options table, …)."""
    if draw(st.integers(0, 3)) == 0:
        task = data.setdefault("task", {})
        for key in PATH_KEYS:
            task.pop(key, None)
        path = draw(st.sampled_from(PATH_GRAFTS))
        task.update(copy.deepcopy(path))
        return f"path {path}"
    where, value = draw(st.sampled_from(GRAFTS))
    table = data
    for key in where[:-1]:
        if not isinstance(table.get(key), dict):
            table[key] = {}
        table = table[key]
    table[where[-1]] = copy.deepcopy(value)
    return f"grafted {where} = {value!r}"


@st.composite
def mutated_tables(draw: Any, data: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """1-3 mutations of the parsed tables, and what each did (for the failure message)."""
    data = copy.deepcopy(data)
    done = [graft(draw, data) for _ in range(draw(st.integers(0, 2)))]
    for _ in range(draw(st.integers(1, 3))):
        paths = list(nodes(data))
        operation = draw(st.sampled_from(OPERATIONS))
        if not paths:
            operation = "add"
        if operation == "section":
            sections = [key for key, value in data.items() if isinstance(value, dict)]
            if sections:
                key = draw(st.sampled_from(sections))
                del data[key]
                done.append(f"deleted [{key}]")
                continue
            operation = "add"
        if operation == "add":
            tables = [(), *(p for p in paths if isinstance(_at(data, p), dict))]
            where = draw(st.sampled_from(tables))
            key = draw(st.one_of(st.sampled_from(KEYS), st.text(min_size=1, max_size=5)))
            value = draw(values)
            _at(data, where)[key] = value
            done.append(f"set {(*where, key)} = {value!r}")
            continue
        path = draw(st.sampled_from(paths))
        parent, key = _at(data, path[:-1]), path[-1]
        if operation == "delete":
            del parent[key]
            done.append(f"deleted {path}")
        elif operation == "misspell" and isinstance(key, str):
            new = misspell(draw, key)
            parent[new] = parent.pop(key)
            done.append(f"renamed {path} to {new!r}")
        elif operation == "move":
            source = draw(st.sampled_from(paths))
            parent[key] = copy.deepcopy(_at(data, source))
            done.append(f"set {path} to the value of {source}: {parent[key]!r}")
        elif operation == "related":
            parent[key] = related(draw, parent[key])
            done.append(f"set {path} = {parent[key]!r}")
        else:
            parent[key] = draw(values)
            done.append(f"set {path} = {parent[key]!r}")
    return data, done


STRAY = [b"\x00", b"\xff", b"\xfe", b"\xc3\x28", b"\xed\xa0\x80", b"\xef\xbb\xbf", b"\x80"]
STRAY += [b"\r", b"\t", b"\x0b", b"\x7f", b"=", b"[", b"]", b'"', b"'", b"#", b"\n[robot]\n"]
STRAY += [b"\n[[task]]\n", b'"""', b"\\", b"{", b",", b"\n= 1\n", b"\xe2\x80\xa8"]


@st.composite
def mutated_bytes(draw: Any, content: bytes) -> tuple[bytes, list[str]]:
    """1-3 byte-level mutations of ``content``: truncation, stray bytes, lines doubled or cut."""
    done = []
    for _ in range(draw(st.integers(1, 3))):
        how = draw(st.sampled_from(["truncate", "insert", "duplicate", "delete", "flip"]))
        lines = content.splitlines(keepends=True)
        if how == "truncate":
            at = draw(st.integers(0, len(content)))
            content = content[:at]
            done.append(f"truncated at byte {at}")
        elif how == "insert":
            stray = draw(st.one_of(st.sampled_from(STRAY), st.binary(min_size=1, max_size=4)))
            at = draw(st.integers(0, len(content)))
            content = content[:at] + stray + content[at:]
            done.append(f"inserted {stray!r} at byte {at}")
        elif how == "flip" and content:
            at = draw(st.integers(0, len(content) - 1))
            byte = bytes([draw(st.integers(0, 255))])
            content = content[:at] + byte + content[at + 1 :]
            done.append(f"byte {at} set to {byte!r}")
        elif lines:
            i = draw(st.integers(0, len(lines) - 1))
            if how == "duplicate":  # a key twice, or a table header twice: a TOML error
                lines.insert(i, lines[i] if lines[i].endswith(b"\n") else lines[i] + b"\n")
                done.append(f"line {i + 1} duplicated: {lines[i]!r}")
            else:
                done.append(f"line {i + 1} deleted: {lines.pop(i)!r}")
            content = b"".join(lines)
    return content, done


# --- running a command and checking what it did -----------------------------------------------


class HungCommandError(Exception):
    """A command ran longer than :data:`TIMEOUT`."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`HungCommandError` inside the command after ``seconds`` (a hang)."""

    def expire(signum: int, frame: Any) -> None:
        raise HungCommandError(f"the command ran longer than {seconds} s")

    if not hasattr(signal, "setitimer"):  # pragma: no cover - Windows: no interval timers
        yield
        return
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def invoke(args: list[str], what: str, counter: str) -> Result:
    """Run ``predik ARGS`` in-process; assert a clean exit (0, 1 or 2), never a traceback."""
    with time_limit(TIMEOUT):
        result = CliRunner().invoke(main, args, catch_exceptions=True)
    EXIT_CODES.setdefault(counter, Counter())[result.exit_code] += 1
    context = f"{what}\npredik {' '.join(args)}\nexit {result.exit_code}:\n{result.output[-3000:]}"
    exception = result.exception
    assert exception is None or isinstance(exception, SystemExit), (
        f"{type(exception).__name__}: {exception}\n{context}"
    )
    assert result.exit_code in (0, 1, 2), context
    assert "Traceback" not in result.output, context
    if result.exit_code in (1, 2):  # click's clean message, or an output not written
        assert "Error: " in result.output or "could not write" in result.output, context
    return result


def _numbers(value: Any, where: str = "$") -> Iterator[tuple[str, float]]:
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(item, f"{where}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _numbers(item, f"{where}[{i}]")
    elif isinstance(value, int | float) and not isinstance(value, bool):
        yield where, float(value)


def _missing_keys(value: Any, schema: dict[str, Any], where: str = "$") -> list[str]:
    """The schema's required keys missing from ``value``, and undeclared keys, recursively."""
    if schema.get("type") != "object":
        return []
    if not isinstance(value, dict):
        return [f"{where}: not an object"]
    properties = schema.get("properties", {})
    problems = [f"{where}.{key} missing" for key in schema.get("required", ()) if key not in value]
    for key, item in value.items():
        if key in properties:
            problems += _missing_keys(item, properties[key], f"{where}.{key}")
        elif schema.get("additionalProperties") is False:
            problems.append(f"{where}.{key} undeclared")
    return problems


def check_metrics(metrics: Any, finite_range: bool, context: str) -> None:
    """The schema's keys, and every number finite but the NaNs the schema documents."""
    missing = _missing_keys(metrics, METRICS_SCHEMA)
    assert not missing, f"{missing}\n{context}"
    for where, number in _numbers(metrics):
        if math.isfinite(number):
            continue
        timing = where.startswith(("$.cycle_time_s.", "$.solve_time_s."))
        if math.isnan(number) and timing and metrics["cycles"] == 0:
            continue
        if math.isnan(number) and where.startswith("$.range_usage.") and not finite_range:
            continue
        raise AssertionError(f"{where} = {number} in the metrics\n{context}")


def _has_finite_range(scenario: str) -> bool:
    """Whether a joint of the scenario has a finite range it can move in (else range_usage NaN)."""
    bounds = load_scenario(scenario).bounds
    lo, hi = bounds.of(0)
    return bool(((lo > -math.inf) & (hi < math.inf) & (hi - lo >= HELD_RANGE)).any())


def run_checked(
    scenario: str, extra: list[str], what: str, counter: str, json_path: Path | None
) -> Result:
    """``predik run SCENARIO EXTRA``; on exit 0 the JSON (if asked) holds finite metrics."""
    args = ["run", scenario, *extra]
    result = invoke(args, what, counter)
    if result.exit_code == 0 and json_path is not None:
        context = f"{what}\npredik {' '.join(args)}\n{result.output[-2000:]}"
        assert json_path.is_file(), context
        metrics = json.loads(json_path.read_text(encoding="utf-8"))
        check_metrics(metrics, _has_finite_range(scenario), context)
    return result


# --- the tests ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _run_mutant(folder: Path, content: bytes, what: str, counter: str) -> None:
    scenario = folder / "mutant.toml"
    scenario.write_bytes(content)
    metrics = folder / "metrics.json"
    metrics.unlink(missing_ok=True)
    extra = ["--duration", DURATION, "--json", str(metrics)]
    run_checked(str(scenario), extra, what, counter, metrics)


def _run_table_mutant(path: Path, folder: Path, data: st.DataObject, counter: str) -> None:
    tables = tomllib.loads(path.read_text(encoding="utf-8"))
    mutant, done = data.draw(mutated_tables(tables))
    text = dumps(mutant)
    _run_mutant(folder, text.encode("utf-8"), f"{path.name}: {done}\n{text}", counter)


@pytest.mark.parametrize("path", FILE_PARAMS)
@fuzz_settings(60)
@given(data=st.data())
def test_mutated_tables_exit_cleanly(path: Path, folder: Path, data: st.DataObject) -> None:
    _run_table_mutant(path, folder, data, f"tables/{path.stem}")


@pytest.mark.slow
@pytest.mark.parametrize("path", FILE_PARAMS)
@fuzz_settings(250)
@given(data=st.data())
def test_more_mutated_tables_exit_cleanly(path: Path, folder: Path, data: st.DataObject) -> None:
    # Other derandomised examples than the test above (hypothesis seeds by the test's name).
    _run_table_mutant(path, folder, data, f"tables (slow)/{path.stem}")


@pytest.mark.parametrize("path", FILE_PARAMS)
@fuzz_settings(30)
@given(data=st.data())
def test_mutated_bytes_exit_cleanly(path: Path, folder: Path, data: st.DataObject) -> None:
    mutant, done = data.draw(mutated_bytes(path.read_bytes()))
    _run_mutant(folder, mutant, f"{path.name}: {done}", f"bytes/{path.stem}")


@pytest.mark.parametrize("path", FILE_PARAMS)
def test_a_duplicate_key_or_table_is_a_clean_toml_error(path: Path, folder: Path) -> None:
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    for i, line in enumerate(lines):
        # A value line (key = …) or a table header, written twice (not a row of an array).
        if not re.match(r"(\[[\w.-]+\]|[A-Za-z_][\w-]*\s*=)", line):
            continue
        twice = "".join([*lines[: i + 1], line, *lines[i + 1 :]])
        scenario = folder / "twice.toml"
        scenario.write_text(twice, encoding="utf-8")
        result = invoke(["run", str(scenario), "--duration", DURATION], line, "duplicates")
        assert result.exit_code == 1, result.output
        assert f"cannot read scenario file {str(scenario)!r}" in result.output.replace("\n", "")


# The options of `predik run`, good and bad; None leaves the option out.
# The good values are listed several times: most runs get past the options to a simulation.
CONTROLLERS = ["predictive", "local-qp", "pinv", "pink"] * 3 + ["bogus", "", "PREDICTIVE"]
ORDERS = ["1", "2", "3"] * 3 + ["0", "4", "-1", "x", "1.5", "", "1e0"]
DURATIONS = ["0.005", "0.003", "0.0011"] * 4 + ["0.0004", "0", "-1", "nan", "inf", "-inf"]
DURATIONS += ["1e-300", "5e-324", "abc", "", "0x10", " 0.004"]


def _path(folder: Path, kind: str, suffix: str) -> str:
    """A path for an output: fresh, nested, an existing folder or file, or unwritable."""
    blocker = folder / "a-file"
    blocker.write_text("x", encoding="utf-8")
    (folder / "a-folder").mkdir(exist_ok=True)
    return {
        "fresh": str(folder / f"out{suffix}"),
        "nested": str(folder / "new" / "deeper" / f"out{suffix}"),
        "folder": str(folder / "a-folder"),
        "file": str(blocker),
        "under-file": str(blocker / f"out{suffix}"),
        "proc": f"/proc/predik/out{suffix}",
        "long": str(folder / ("n" * 300 + suffix)),
        "empty": "",
        "dot": ".",
    }[kind]


PATH_KINDS = ["fresh", "nested"] * 4 + [
    "folder",
    "file",
    "under-file",
    "proc",
    "long",
    "empty",
    "dot",
]


@pytest.mark.parametrize("scenario", BUILTINS)
@fuzz_settings(25)
@given(
    kind=st.none() | st.sampled_from(CONTROLLERS),
    order=st.none() | st.sampled_from(ORDERS),
    duration=st.sampled_from(DURATIONS),
    json_kind=st.none() | st.sampled_from(PATH_KINDS),
    log_kind=st.none() | st.sampled_from(PATH_KINDS),
    # Figures take a second: asked rarely, and mostly where they cannot be written.
    plots_kind=st.sampled_from([None] * 6 + ["fresh", "file", "under-file", "proc", "long"]),
)
def test_random_run_options_exit_cleanly(
    scenario: str,
    tmp_path_factory: pytest.TempPathFactory,
    kind: str | None,
    order: str | None,
    duration: str,
    json_kind: str | None,
    log_kind: str | None,
    plots_kind: str | None,
) -> None:
    folder = tmp_path_factory.mktemp("options")
    args = ["--duration", duration]
    if kind is not None:
        args += ["--controller", kind]
    if order is not None:
        args += ["--order", order]
    json_path = None
    if json_kind is not None:
        args += ["--json", _path(folder, json_kind, ".json")]
        json_path = Path(args[-1]) if json_kind in ("fresh", "nested") else None
    if log_kind is not None:
        args += ["--log", _path(folder, log_kind, ".npz")]
    if plots_kind is not None:
        args += ["--plots", _path(folder, plots_kind, "")]
    result = run_checked(scenario, args, "options", f"options/{scenario}", json_path)
    if result.exit_code == 0 and log_kind in ("fresh", "nested"):
        assert Path(_path(folder, log_kind, ".npz")).stat().st_size > 0


@fuzz_settings(4)
@given(
    scenario=st.sampled_from(["paper-planar4", str(SCENARIOS / "planar4_fast_circle.toml")]),
    duration=st.sampled_from(["0.003", "0.0011", "0", "nan", "1e-300"]),
    out_kind=st.sampled_from(["fresh", "nested", "file", "under-file", "proc"]),
)
def test_random_compare_options_exit_cleanly(
    tmp_path_factory: pytest.TempPathFactory, scenario: str, duration: str, out_kind: str
) -> None:
    folder = tmp_path_factory.mktemp("compare")
    out = _path(folder, out_kind, "")
    args = ["compare", scenario, "--duration", duration, "--out", out]
    result = invoke(args, "compare", "compare")
    if result.exit_code == 0:
        entries = json.loads((Path(out) / "metrics.json").read_text(encoding="utf-8"))
        finite_range = _has_finite_range(scenario)
        for metrics in entries:
            check_metrics(metrics, finite_range, f"predik {' '.join(args)}")


@pytest.mark.parametrize(
    "scenario",
    ["", " ", "n" * 300, "n" * 300 + ".toml", "/dev/zero", "/dev/null", "/", ".", "-", "nan"],
)
def test_a_strange_scenario_argument_exits_cleanly(scenario: str) -> None:
    result = invoke(["run", scenario, "--duration", DURATION], "scenario argument", "argument")
    assert result.exit_code in (1, 2)


@pytest.fixture(scope="module", autouse=True)
def _report() -> Iterator[None]:
    """With ``PREDIK_FUZZ_REPORT`` set, print the exit codes per test after the module."""
    yield
    if os.environ.get("PREDIK_FUZZ_REPORT"):
        total: Counter[int] = Counter()
        for name, counts in sorted(EXIT_CODES.items()):
            total.update(counts)
            print(f"\n{name}: {dict(sorted(counts.items()))}", end="")
        print(f"\nall: {dict(sorted(total.items()))}, {sum(total.values())} commands")
