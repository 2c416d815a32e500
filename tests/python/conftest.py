"""pytest set-up shared by the Python tests.

Hypothesis: under `make test` (HYPOTHESIS_PROFILE=ci, set by mk/40-python.mk) and under CI=true
the examples are derandomized, so a run is reproducible and a red build points at a real change,
not at a new random draw. Plain `pytest` draws fresh examples on every run (and keeps failures in
.hypothesis/), which is where new corner cases are found; `HYPOTHESIS_PROFILE=ci pytest`
reproduces a `make test` run, `HYPOTHESIS_PROFILE=default make test` draws fresh ones.
"""
import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default"))
