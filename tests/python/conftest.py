"""pytest set-up shared by the Python tests.

Hypothesis: under CI (CI=true, as .ci/run is started) the examples are derandomized, so a CI run
is reproducible and a red build points at a real change, not at a new random draw. Locally the
default profile draws fresh examples on every run (and keeps failures in .hypothesis/), which is
where new corner cases are found; `HYPOTHESIS_PROFILE=ci pytest` reproduces a CI run.
"""
import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default"))
