"""Time profiles shared by the roads and the loads of a scenario.

Plain Python, no ROS.
"""
from __future__ import annotations

import math


def half_cosine_ramp(time_s: float, start_time_s: float, ramp_time_s: float) -> float:
    """Smooth 0 -> 1 window ``(1 - cos(pi tau / ramp_time_s)) / 2`` from ``start_time_s`` over ``ramp_time_s``.

    0 up to and at ``start_time_s``, 1 from ``start_time_s + ramp_time_s`` on (at once
    after ``start_time_s`` when ``ramp_time_s`` <= 0). It fades roads in (so a run
    starts at rest) and ramps a payload in (:mod:`suspension_core.payload`).
    """
    tau = time_s - start_time_s
    if tau <= 0.0:
        return 0.0
    if ramp_time_s <= 0.0 or tau >= ramp_time_s:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * tau / ramp_time_s))
