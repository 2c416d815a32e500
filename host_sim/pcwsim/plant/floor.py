"""The floor under the wheels: patches of the world with their own friction coefficient.

    from pcwsim.plant.floor import Floor, Patch
    ice = Floor([Patch(0.5, -5.0, 1.0, 5.0, mu=0.1)])      # a 0.5 m strip of ice across x
    plant.set_floor(ice)                                    # Plant or CPlant

While a wheel's contact point (world frame) lies in a patch, the patch's ``mu`` replaces that
wheel's base ``mu`` (``PlantParams.mu`` / ``set_ground``); where patches overlap the last one
wins. Rectangles are half-open, ``x0 <= x < x1`` and ``y0 <= y < y1``. The plant looks the mu up
at the start of every step; when it changes, the step uses the new friction circle (the same
effect as ``set_ground`` at that instant). Both plants do exactly this (host_sim/plant_c/src/
pcw_floor.c is the C side), so a floor run can be compared between them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

MAX_PATCHES = 32
"""Patches a floor may have (the C plant's fixed table)."""


@dataclasses.dataclass(frozen=True)
class Patch:
    """A world rectangle ``[x0, x1) x [y0, y1)`` [m] with friction coefficient ``mu``."""
    x0: float
    y0: float
    x1: float
    y1: float
    mu: float

    def __post_init__(self):
        vals = (self.x0, self.y0, self.x1, self.y1, self.mu)
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f"patch values must be finite: {vals}")
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise ValueError(f"patch needs x0 < x1 and y0 < y1: {vals}")
        if self.mu < 0.0:
            raise ValueError(f"patch mu must be >= 0: {self.mu}")

    def __iter__(self):
        return iter((float(self.x0), float(self.y0), float(self.x1), float(self.y1),
                     float(self.mu)))


class Floor:
    """An ordered set of patches (later ones on top)."""

    def __init__(self, patches=()):
        self.patches = tuple(p if isinstance(p, Patch) else Patch(*p) for p in patches)
        if len(self.patches) > MAX_PATCHES:
            raise ValueError(f"at most {MAX_PATCHES} floor patches, got {len(self.patches)}")

    @classmethod
    def from_spec(cls, spec) -> "Floor":
        """From a list of ``[x0, y0, x1, y1, mu]`` or ``{"x0": .., "mu": ..}`` (JSON specs)."""
        out = []
        for item in spec or ():
            if isinstance(item, dict):
                out.append(Patch(**item))
            else:
                out.append(Patch(*item))
        return cls(out)

    def as_spec(self) -> list:
        return [list(p) for p in self.patches]

    def mu_at(self, x: float, y: float, base: float) -> float:
        """The friction coefficient at world point (x, y) over a base ``mu``."""
        mu = base
        for p in self.patches:
            if p.x0 <= x < p.x1 and p.y0 <= y < p.y1:
                mu = float(p.mu)
        return mu

    def wheel_mu(self, pose, pwx, pwy, base) -> np.ndarray:
        """mu per wheel for contact points ``(pwx, pwy)`` (B frame) at world ``pose``.

        The arithmetic of pcw_floor.c, operation for operation, so both plants switch a wheel's
        mu at the same step."""
        x0, y0, th = pose
        c, s = math.cos(th), math.sin(th)
        return np.array([self.mu_at(x0 + c * pwx[i] - s * pwy[i], y0 + s * pwx[i] + c * pwy[i],
                                    float(base[i])) for i in range(4)])

    def __repr__(self) -> str:
        return f"Floor({list(self.patches)!r})"
