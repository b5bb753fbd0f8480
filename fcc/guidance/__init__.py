"""Guidance: point navigation along mission legs (paper section 4.1)."""

from fcc.guidance.point_nav import (
    GuidanceOutput,
    GuidanceParams,
    future_position,
    leg_guidance,
    passed_finish_line,
    wrap_pi,
)

__all__ = ["GuidanceOutput", "GuidanceParams", "future_position", "leg_guidance", "passed_finish_line", "wrap_pi"]
