"""Stability study on stiff and extreme cases (docs/design.md §7): :func:`run_stability`."""

from compare.stability.cases import CASES, StabilityCase, case_names, get_case
from compare.stability.study import run_case, run_stability, verdict

__all__ = ["CASES", "StabilityCase", "case_names", "get_case", "run_case", "run_stability", "verdict"]
