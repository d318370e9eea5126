"""The experiment runner: plan a scene's sweep, run it, record it (docs/report.md).

-   :mod:`compare.experiment.plan`: scene x sweep -> the list of variants to run.
-   :mod:`compare.experiment.run`: :func:`run_scenes`, the only orchestrator.
-   :mod:`compare.experiment.tasks`: the units of work (one variant; a scene's encoding study).
-   :mod:`compare.experiment.variant_cache`: the on-disk cache of measured variants.
-   :mod:`compare.experiment.stats_records`: metric objects to the summary's record form.
-   :mod:`compare.experiment.images`: the run's EXR files and their metadata.
-   :mod:`compare.experiment.publish`: the atomic stage/swap/recover of the report directory.
-   :mod:`compare.experiment.summary_file`: the ``summary.json`` file: schema, validation, CSV.
-   :mod:`compare.experiment.ladder_run`: a scene's effect ladder and error budget in a run.
-   :mod:`compare.experiment.regression`: the regression check against a baseline (``check.json``).

Layers, lowest first: ``stats_records``, ``images``, ``publish``, ``variant_cache``, ``summary_file``
< ``ladder_run``, ``tasks`` < ``run`` < ``regression`` (the check re-runs a baseline's scenes).
No module imports from a layer above it.
"""

from compare.experiment.plan import ExperimentSettings, Variant, plan_variants
from compare.experiment.run import run_scenes

__all__ = ["ExperimentSettings", "Variant", "plan_variants", "run_scenes"]
