"""The experiment runner: plan a scene's sweep, run it, record it (DESIGN.md §7-§8).

-   :mod:`compare.experiment.plan`: scene x sweep -> the list of variants to run.
-   :mod:`compare.experiment.run`: :func:`run_scenes`, the only orchestrator.
-   :mod:`compare.experiment.record`: the ``summary.json`` schema, provenance, CSV.
"""

from compare.experiment.plan import ExperimentSettings, Variant, plan_scene
from compare.experiment.run import run_scenes

__all__ = ["ExperimentSettings", "Variant", "plan_scene", "run_scenes"]
