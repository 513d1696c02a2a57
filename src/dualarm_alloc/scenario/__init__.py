"""The paper's scenario: current, drag, arc task, simulation, figures, report."""

from .current import CurrentModel, CurrentSeries, GaussMarkov
from .drag import Drag
from .run import METHODS, ScenarioConfig, ScenarioResult, run_scenario, size_sweep
from .task import ArcTask, follow_path, min_change_step

__all__ = [
    "METHODS",
    "ArcTask",
    "CurrentModel",
    "CurrentSeries",
    "Drag",
    "GaussMarkov",
    "ScenarioConfig",
    "ScenarioResult",
    "follow_path",
    "min_change_step",
    "run_scenario",
    "size_sweep",
]
