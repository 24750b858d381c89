"""Register the local baselines (local QPs (3)-(4), pseudo-inverse) as controller kinds.

``local-qp`` and ``pinv`` take their sample time, CLIK gain, solver and the input weight λ from
the scenario's predictive tuning, so that a comparison changes only the resolution method.
Extra settings come from ``scenario.options["local-qp"]`` and ``scenario.options["pinv"]``
(keys of :class:`~predik.controllers.local.LocalQPConfig` and
:class:`~predik.controllers.pinv.PseudoInverseConfig`).
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ..controllers.base import Controller
from ..controllers.local import LocalQPConfig, LocalQPController
from ..controllers.pinv import PseudoInverseConfig, PseudoInverseController
from ..costs.base import Cost, CostSum
from ..costs.terms import InputEffort
from ..exceptions import InvalidInputError, ScenarioError
from .scenario import Scenario, register_controller

_DEFAULT_INPUT_WEIGHT = 5e-3


def input_weight(cost: Cost) -> float:
    """λ of the cost's :class:`InputEffort` terms (their sum), or 5·10⁻³ if it has none."""
    terms = cost.terms if isinstance(cost, CostSum) else (cost,)
    weights = [term.weight for term in terms if isinstance(term, InputEffort)]
    return float(sum(weights)) if weights else _DEFAULT_INPUT_WEIGHT


def _options(scenario: Scenario, kind: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    options = dict(scenario.options.get(kind, {}))
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ScenarioError(
            f"unknown option {unknown[0]!r} for controller {kind!r}; allowed: {', '.join(allowed)}"
        )
    return options


def make_local_qp(scenario: Scenario, order: int | None) -> Controller:
    """The local QP (3) (order 1) or (4) (order 2; default: the scenario's order)."""
    order = scenario.order if order is None else order
    if order not in (1, 2):
        raise InvalidInputError(f"local-qp supports order 1 or 2, got {order!r}")
    tuning = scenario.predictive
    settings: dict[str, Any] = {
        "sample_time": scenario.sample_time,
        "input_weight": input_weight(tuning.cost),
        "clik_gain": tuning.clik_gain,
        "solver": tuning.solver,
        "solver_settings": dict(tuning.solver_settings),
        "start_tolerance": tuning.start_tolerance,
    }
    allowed = tuple(f.name for f in fields(LocalQPConfig) if f.name != "order")
    settings.update(_options(scenario, "local-qp", allowed))
    return LocalQPController(scenario.task, scenario.bounds, LocalQPConfig(order=order, **settings))


def make_pinv(scenario: Scenario, order: int | None) -> Controller:
    """The pseudo-inverse baseline (velocity level only: ``order`` must be 1 or None)."""
    if order not in (None, 1):
        raise InvalidInputError(f"pinv is a velocity-level method: order must be 1, got {order!r}")
    settings: dict[str, Any] = {
        "sample_time": scenario.sample_time,
        "clik_gain": scenario.predictive.clik_gain,
        "start_tolerance": scenario.predictive.start_tolerance,
    }
    settings.update(_options(scenario, "pinv", tuple(f.name for f in fields(PseudoInverseConfig))))
    return PseudoInverseController(scenario.task, scenario.bounds, PseudoInverseConfig(**settings))


register_controller("local-qp", make_local_qp)
register_controller("pinv", make_pinv)
