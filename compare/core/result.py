"""The result type both renderers return."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class NoiseFloor:
    """ΔE00 between two independent halves of a reference's samples (docs/design.md §5).

    The ΔE of the full-sample estimate against the converged image is about half the ΔE between
    two halves (each half has twice the variance); ``mean``/``p95`` are the raw half-vs-half
    figures, as measured.
    """

    mean: float
    p95: float
    map: np.ndarray | None = None            # (H, W) float32 ΔE00 between the halves


@dataclass(frozen=True)
class RenderResult:
    """What a renderer hands to the metrics.

    Attributes
    ----------
    framebuffer
        (H, W, 3) float32, row 0 at the top. Heuristic: the values OpenGL would write to a float
        framebuffer (display-encoded in the ``legacy`` workflow, linear in ``linear``).
        Reference: linear sRGB of ``xyz`` (may be negative or > 1: out of gamut / over range).
    object_id
        (H, W) int32, index into ``scene.objects`` of the object seen at the pixel centre, -1 for
        background.
    xyz
        (H, W, 3) float32 CIE 1931 XYZ, display white Y = 1 (the colour seam, docs/design.md §6).
        None only where the caller left it out (``render_heuristic(..., xyz=False)``).
    wall_s
        Wall time of the render in seconds (one call; timing studies repeat calls).
    settings
        Everything that chose how the image was made (JSON-serialisable).
    renderer
        ``"heuristic"``, ``"reference"`` or ``"gl"``.
    spp, noise_floor, variant, integrator
        Reference only: samples per pixel, its noise floor, the Mitsuba variant and integrator.
    left_out
        Features or stages not run for this scene, with the reason (``{"fog": "scene has no fog"}``).
    extras
        Renderer-specific data (per-pass times, compile time, non-finite counts, ...).
    """

    framebuffer: np.ndarray
    object_id: np.ndarray
    xyz: np.ndarray | None
    wall_s: float
    settings: dict[str, Any]
    renderer: str = "heuristic"
    spp: int | None = None
    noise_floor: NoiseFloor | None = None
    variant: str | None = None
    integrator: str | None = None
    left_out: dict[str, str] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.object_id.shape)  # type: ignore[return-value]

    def framebuffer_8bit(self) -> np.ndarray:
        """(H, W, 3) uint8: ``round_half_even(float32(clamp(v, 0, 1)) * 255)`` (docs/opengl.md §6)."""
        v = np.clip(self.framebuffer.astype(np.float32), np.float32(0), np.float32(1))
        return np.rint(v * np.float32(255)).astype(np.uint8)
