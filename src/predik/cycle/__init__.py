"""One predictive cycle: its terms, the pure builder of its QP, the workspace, the fallbacks.

Layers: the controllers use this package; it uses the tasks, costs, limits, the model and the
QP backends. The route of one cycle (docs/architecture.md): the measured state ξ0 and the
previous prediction q̂ make a :class:`Cycle`; the terms (:mod:`predik.cycle.terms`) make its QP
(:class:`CycleQPBuilder`, or in place :class:`CycleWorkspace`); a backend solves it, the
:class:`FallbackLadder` takes over when it has no solution; the plan's first input is the
command.
"""

from .builder import CycleQP, CycleQPBuilder, CycleRunner, PlainCycle
from .ladder import (
    CycleSolution,
    FallbackLadder,
    Level,
    Rung,
    ScalingWeights,
    fallback_ladder,
    penalise_task,
    scale_task,
    soften_state_rows,
)
from .terms import (
    ConstantRows,
    Cycle,
    CycleRows,
    InputBox,
    InputRateBounds,
    RowBlock,
    StateBounds,
    TaskLinearization,
    TaskRows,
)
from .workspace import CycleWorkspace, LadderWorkspace, ReferenceTables

__all__ = [
    "ConstantRows",
    "Cycle",
    "CycleQP",
    "CycleQPBuilder",
    "CycleRows",
    "CycleRunner",
    "CycleSolution",
    "CycleWorkspace",
    "FallbackLadder",
    "InputBox",
    "InputRateBounds",
    "LadderWorkspace",
    "Level",
    "PlainCycle",
    "ReferenceTables",
    "RowBlock",
    "Rung",
    "ScalingWeights",
    "StateBounds",
    "TaskLinearization",
    "TaskRows",
    "fallback_ladder",
    "penalise_task",
    "scale_task",
    "soften_state_rows",
]
