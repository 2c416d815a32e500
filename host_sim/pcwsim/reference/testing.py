"""Hypothesis strategies for the reference and cross-check tests (dev dependency only)."""
from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from .params import Params

_f = dict(allow_nan=False, allow_infinity=False, width=64)

angle = st.floats(-np.pi, np.pi, **_f)
phis = st.lists(angle, min_size=4, max_size=4).map(np.array)
# Twists up to the robot's useful range: 1.5 m/s, 3 rad/s.
speed = st.floats(-1.5, 1.5, **_f)
yaw_rate = st.floats(-3.0, 3.0, **_f)
twists = st.tuples(speed, speed, yaw_rate).map(np.array)
accels = st.tuples(st.floats(-5, 5, **_f), st.floats(-5, 5, **_f), st.floats(-20, 20, **_f)).map(np.array)
# Wrenches up to 900 N / 150 N m: beyond 4 mu Q = 745 N, so that limits bind, redistribution
# takes 1..5 passes and some requests are infeasible (all branches of the algorithm).
wrenches = st.tuples(st.floats(-900, 900, **_f), st.floats(-900, 900, **_f),
                     st.floats(-150, 150, **_f)).map(np.array)
payloads = st.tuples(st.floats(0.0, 200.0, **_f), st.floats(0.0, 30.0, **_f)).map(
    lambda t: Params(payload_mass=t[0], payload_izz=t[1]))
