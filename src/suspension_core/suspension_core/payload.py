"""A payload on the sprung mass (a passenger getting in, luggage): its weight on the chassis.

The payload acts as a vertical force ``F = -m_payload g r(t)`` on the chassis (downward),
ramped in by the half-cosine window ``r(t)`` of
:func:`suspension_core.profiles.half_cosine_ramp` from ``start_time_s`` over
``ramp_time_s`` (an ideal step at ``start_time_s`` when ``ramp_time_s`` is 0). Only the
weight is modelled: the payload's inertia is not added to ``m_s``.

Both plant backends take it as the option ``payload`` (:mod:`quarter_car_sim.plant`) and
evaluate :meth:`Payload.force_n` where they evaluate the road; the heights and the
deflection stay relative to the *unloaded* static equilibrium, so the passive linear
car settles at ``z_def = -m g / k`` and ``z_s = -m g (1/k + 1/k_t)``. Built from the
``payload:`` block of a scenario file (:mod:`quarter_car_sim.scenario`)::

    payload:
      mass_kg: 100.0        # >= 0
      start_time_s: 1.0     # >= 0 (default 0)
      ramp_time_s: 2.0      # >= 0 (default 0: ideal step)

Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from suspension_core.fields import MappingFields
from suspension_core.profiles import half_cosine_ramp


@dataclass(frozen=True)
class Payload:
    """A payload of ``mass_kg`` put on the chassis from ``start_time_s`` over ``ramp_time_s``.

    Attributes
    ----------
    mass_kg : float
        Payload mass [kg].
    start_time_s : float
        When the load starts to come on [s].
    ramp_time_s : float
        Duration of the half-cosine ramp [s]; 0: the whole load at ``start_time_s``.
    """

    mass_kg: float
    start_time_s: float = 0.0
    ramp_time_s: float = 0.0

    def load_fraction(self, time_s: float) -> float:
        """Share of the payload on the chassis at ``time_s`` (0 before the start, 1 after the ramp)."""
        if self.ramp_time_s <= 0.0:  # an ideal step: seen from the sample at start_time_s on
            return 1.0 if time_s >= self.start_time_s else 0.0
        return half_cosine_ramp(time_s, self.start_time_s, self.ramp_time_s)

    def force_n(self, time_s: float, gravity_m_s2: float) -> float:
        """Vertical force on the chassis at ``time_s`` [N], positive upward (so <= 0)."""
        return -self.mass_kg * gravity_m_s2 * self.load_fraction(time_s)


def payload_from_mapping(data: Any, source: str | Path = "<mapping>", prefix: str = "scenario.payload") -> Payload:
    """Validate and build a :class:`Payload` from its mapping (the ``payload:`` block of a scenario).

    Raises
    ------
    ConfigError
        Not a mapping, a missing ``mass_kg``, a negative or non-finite number, an unknown
        field (the message names the file and the field).
    """
    fields = MappingFields(data, source, prefix)
    payload = Payload(mass_kg=fields.number("mass_kg", minimum=0.0),
                      start_time_s=fields.number("start_time_s", 0.0, minimum=0.0),
                      ramp_time_s=fields.number("ramp_time_s", 0.0, minimum=0.0))
    fields.finish()
    return payload
