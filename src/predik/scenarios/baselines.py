"""The local baselines (local QPs (3)-(4), pseudo-inverse), controller kinds of the scenarios.

``local-qp`` and ``pinv`` read the scenario's :class:`~predik.controllers.tuning.Tuning` (sample
time, CLIK gain, λ, W, q̄, solver, tolerances), as the predictive controller does, so that a
comparison changes only the resolution method.
Extra settings come from ``scenario.options["local-qp"]`` and ``scenario.options["pinv"]``
(keys of :class:`~predik.controllers.local.LocalQPConfig` and
:class:`~predik.controllers.pinv.PseudoInverseConfig`). Both are entries of the table
:data:`predik.scenarios.scenario._CONTROLLERS`; :func:`check_options` builds them when a
scenario file is loaded, so that a bad option is refused then and not when they first run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

from ..controllers.base import Controller
from ..controllers.local import LocalQPConfig, LocalQPController
from ..controllers.pinv import PseudoInverseConfig, PseudoInverseController
from ..exceptions import InvalidInputError, ScenarioError
from ..validation import as_flag, as_integer, as_number, as_table, as_text, located

if TYPE_CHECKING:  # predik.scenarios.scenario imports this module for its table
    from .scenario import Scenario


# A configuration field's annotation -> the check of an option's value (the dataclasses check
# their numbers' ranges and arrays themselves, not a flag or a table).
_VALUE_CHECKS: dict[str, Callable[[str, Any], Any]] = {
    "bool": as_flag,
    "int": as_integer,
    "float": as_number,
    "str": as_text,
    "dict[str, Any]": as_table,
}


def _options(
    scenario: Scenario, kind: str, config: type, exclude: tuple[str, ...] = ()
) -> dict[str, Any]:
    """``scenario.options[kind]``: fields of ``config`` (but ``exclude``) of the right types."""
    options = dict(scenario.options.get(kind, {}))
    types = {f.name: str(f.type) for f in fields(config) if f.name not in exclude}
    unknown = sorted(set(options) - set(types))
    if unknown:
        raise ScenarioError(
            f"unknown option {unknown[0]!r} for controller {kind!r} in [options.{kind}]; "
            f"allowed: {', '.join(types)}"
        )
    for key, value in options.items():
        check = _VALUE_CHECKS.get(types[key])
        if check is not None:
            check(key, value)
    return options


def make_local_qp(scenario: Scenario, order: int | None) -> Controller:
    """The local QP (3) (order 1) or (4) (order 2; default: the scenario's order).

    At k = 1 ``rate_limit`` defaults to the scenario's ``velocity_rate_limit``. A scenario
    with obstacles (``scenario.collision``) gives the QP its one-step distance rows, with the
    same scene and margin as the predictive controller's distance rows
    (:class:`~predik.controllers.local.LocalQPConfig` ``collision``; ``distance_rows`` may be
    set in ``[options.local-qp]``).
    """
    order = scenario.order if order is None else order
    if order not in (1, 2):
        raise InvalidInputError(f"local-qp supports order 1 or 2, got {order!r}")
    config = LocalQPConfig.from_tuning(
        scenario.tuning,
        order=order,
        rate_limit=order == 1 and scenario.velocity_rate_limit,
        collision=scenario.collision,
    )
    options = _options(scenario, "local-qp", LocalQPConfig, ("order", "collision"))
    config = replace(config, **options)
    return LocalQPController(scenario.task, scenario.bounds, config)


def make_pinv(scenario: Scenario, order: int | None) -> Controller:
    """The pseudo-inverse baseline (velocity level only: ``order`` must be 1 or None)."""
    if order not in (None, 1):
        raise InvalidInputError(f"pinv is a velocity-level method: order must be 1, got {order!r}")
    config = PseudoInverseConfig.from_tuning(scenario.tuning)
    config = replace(config, **_options(scenario, "pinv", PseudoInverseConfig))
    return PseudoInverseController(scenario.task, scenario.bounds, config)


# kind: (its factory, the orders at which check_options builds it: those predik compare runs).
_CHECKED: dict[str, tuple[Callable[[Scenario, int | None], Controller], tuple[int, ...]]] = {
    "local-qp": (make_local_qp, (1, 2)),
    "pinv": (make_pinv, (1,)),
}
OPTION_KINDS: tuple[str, ...] = tuple(_CHECKED)
"""The controller kinds of predik that read a table ``[options.<kind>]``."""


def check_options(scenario: Scenario) -> None:
    """Build every controller of :data:`OPTION_KINDS` the scenario has options for.

    A bad option is then refused when the scenario is loaded, as it would be when that
    controller runs, with the table named (``"[options.local-qp] …"``).

    Raises:
        ScenarioError: An unknown option, or a value the controller refuses.
    """
    for kind, (factory, orders) in _CHECKED.items():
        if kind in scenario.options:
            with located(f"[options.{kind}]"):
                for order in orders:
                    factory(scenario, order)
