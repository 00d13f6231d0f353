"""A speed profile: target speed over time, and the road's grade over the distance along it.

The road is a place, not a time: it is laid out by the profile's own target trace, the distance
the target speed covers (exact for a speed linear between rows), so the road stands at each row
where the file puts it, and a vehicle that lags behind the target, or runs ahead, still rides the
road the file gives. Built from plain lists; reading CSV files is the harness's business.
"""

from __future__ import annotations

import bisect
from typing import Optional, Sequence


class SpeedProfile:
    """Target speed (m/s) at any time, linear between the given points; grade (%) at any
    distance along the road (by default the one the target covers), linear between the points'
    distances.

    Rows where the target stands still share a distance: if the grade changes over them, the
    road steps there, from the grade the vehicle rides in on to the last such row's, the one it
    meets when it moves on (a grade worked out from altitudes gives each inner row twice, at one
    time, with the grade before and after it: a step there too, so each segment's grade holds
    over its distance). Before the start (a vehicle rolled back) the road has the grade it starts
    with, past the end distance the last row's grade.
    """

    def __init__(self, t_s: Sequence[float], speed_mps: Sequence[float],
                 grade_pct: Optional[Sequence[float]] = None,
                 distance_m: Optional[Sequence[float]] = None):
        """``distance_m``: each row's place along the road, when the road is not the one the
        target covers (a profile whose speeds were fitted to a slower vehicle keeps its file's
        road); by default the target speed integrated from the start."""
        if len(t_s) == 0 or len(t_s) != len(speed_mps):
            raise ValueError("speed profile: t_s and speed_mps must be non-empty and equally long")
        if grade_pct is None:
            grade_pct = [0.0] * len(t_s)
        if len(grade_pct) != len(t_s):
            raise ValueError("speed profile: grade_pct must be as long as t_s")
        if any(b < a for a, b in zip(t_s, t_s[1:])):
            raise ValueError("speed profile: t_s must not decrease")
        if any(v < 0.0 for v in speed_mps):
            raise ValueError("speed profile: speed_mps must not be negative (it lays out the road)")
        self.t_s = tuple(float(t) for t in t_s)
        self.speed_mps = tuple(float(v) for v in speed_mps)
        self.grade_pct = tuple(float(g) for g in grade_pct)
        if distance_m is None:
            x = 0.0
            distance = [x]
            for i in range(len(self.t_s) - 1):
                x += 0.5 * (self.speed_mps[i] + self.speed_mps[i + 1]) * (self.t_s[i + 1]
                                                                           - self.t_s[i])
                distance.append(x)
        else:
            distance = [float(x) for x in distance_m]
            if len(distance) != len(self.t_s) or any(b < a for a, b in zip(distance,
                                                                           distance[1:])):
                raise ValueError("speed profile: distance_m must be as long as t_s and must "
                                 "not decrease")
        #: Each row's distance along the road: by default the target speed integrated from the
        #: start.
        self.distance_m = tuple(distance)
        self._i = 0  # segment of the last lookup: queries usually move forward by small steps
        self._j = 0  # the same for distance lookups

    @property
    def duration_s(self) -> float:
        return self.t_s[-1]

    def speed_at(self, t_s: float) -> float:
        """Target speed at ``t_s``; the end values hold outside the profile."""
        ts = self.t_s
        last = len(ts) - 1
        if t_s <= ts[0]:
            return self.speed_mps[0]
        if t_s >= ts[last]:
            return self.speed_mps[last]
        i = self._i
        if not (ts[i] <= t_s < ts[i + 1]):
            i = bisect.bisect_right(ts, t_s) - 1
            self._i = i
        span = ts[i + 1] - ts[i]
        f = (t_s - ts[i]) / span if span > 0.0 else 0.0
        return self.speed_mps[i] + (self.speed_mps[i + 1] - self.speed_mps[i]) * f

    def grade_at(self, distance_m: float) -> float:
        """The road's grade (%) ``distance_m`` along it (see the class for steps and ends)."""
        xs = self.distance_m
        last = len(xs) - 1
        if distance_m < xs[0]:
            distance_m = xs[0]
        if distance_m >= xs[last]:
            return self.grade_pct[last]
        j = self._j
        if not (xs[j] <= distance_m < xs[j + 1]):
            # The last row at or before the distance: of rows sharing one, the last (the grade
            # met moving on); then xs[j] < xs[j + 1].
            j = bisect.bisect_right(xs, distance_m) - 1
            self._j = j
        f = (distance_m - xs[j]) / (xs[j + 1] - xs[j])
        return self.grade_pct[j] + (self.grade_pct[j + 1] - self.grade_pct[j]) * f
