"""The local baselines (local QPs (3)-(4), pseudo-inverse), controller kinds of the scenarios.

``local-qp`` and ``pinv`` read the scenario's :class:`~predik.controllers.tuning.Tuning` (sample
time, CLIK gain, λ, W, q̄, solver, tolerances), as the predictive controller does, so that a
comparison changes only the resolution method.
Extra settings come from ``scenario.options["local-qp"]`` and ``scenario.options["pinv"]``
(keys of :class:`~predik.controllers.local.LocalQPConfig` and
:class:`~predik.controllers.pinv.PseudoInverseConfig`). Both are entries of the table
:data:`predik.scenarios.scenario._CONTROLLERS`.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

from ..controllers.base import Controller
from ..controllers.local import LocalQPConfig, LocalQPController
from ..controllers.pinv import PseudoInverseConfig, PseudoInverseController
from ..exceptions import InvalidInputError, ScenarioError

if TYPE_CHECKING:  # predik.scenarios.scenario imports this module for its table
    from .scenario import Scenario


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
    config = LocalQPConfig.from_tuning(scenario.tuning, order=order)
    allowed = tuple(f.name for f in fields(LocalQPConfig) if f.name != "order")
    config = replace(config, **_options(scenario, "local-qp", allowed))
    return LocalQPController(scenario.task, scenario.bounds, config)


def make_pinv(scenario: Scenario, order: int | None) -> Controller:
    """The pseudo-inverse baseline (velocity level only: ``order`` must be 1 or None)."""
    if order not in (None, 1):
        raise InvalidInputError(f"pinv is a velocity-level method: order must be 1, got {order!r}")
    config = PseudoInverseConfig.from_tuning(scenario.tuning)
    allowed = tuple(f.name for f in fields(PseudoInverseConfig))
    config = replace(config, **_options(scenario, "pinv", allowed))
    return PseudoInverseController(scenario.task, scenario.bounds, config)
