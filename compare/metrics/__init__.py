"""Colour metrics: per-pixel CIELAB ΔE, pooled statistics by region, banding, FLIP.

Definitions, parameters and thresholds with their sources: docs/metrics.md.

>>> from compare.metrics import compare_images
>>> cmp = compare_images(reference_result, test_result)      # doctest: +SKIP
>>> cmp.stats["interior"]["p95"], cmp.banding.banding_score  # doctest: +SKIP
"""

from compare.metrics.banding import BandingParameters, BandingResult, banding_index
from compare.metrics.cambi import CambiResult
from compare.metrics.comparison import Comparison, compare_images
from compare.metrics.delta_e import DELTA_E_METHODS, delta_E_CIE2000_split, delta_E_CIE2000_XYZ, delta_E_map
from compare.metrics.encoding import ENCODINGS, STUDY_ENCODINGS, encoding_study
from compare.metrics.flip import flip_ldr
from compare.metrics.lab import XYZ_to_Lab_shared, prepare_xyz
from compare.metrics.masks import region_masks
from compare.metrics.pooling import PooledStats, pool

__all__ = [
    "DELTA_E_METHODS",
    "ENCODINGS",
    "STUDY_ENCODINGS",
    "BandingParameters",
    "BandingResult",
    "CambiResult",
    "Comparison",
    "PooledStats",
    "XYZ_to_Lab_shared",
    "banding_index",
    "compare_images",
    "delta_E_CIE2000_XYZ",
    "delta_E_CIE2000_split",
    "delta_E_map",
    "encoding_study",
    "flip_ldr",
    "pool",
    "prepare_xyz",
    "region_masks",
]
