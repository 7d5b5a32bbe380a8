import os
import sys

# Tests import data_synth from the checkout (it also ships in the wheel).
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(__file__))

from hypothesis import settings  # noqa: E402

# CI runs the property tests with a fixed derivation of examples (reproducible); local runs
# explore new examples each time.
settings.register_profile("ci", derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture(scope="module")
def dem(tmp_path_factory):
    """An fBm 129² heightfield saved as .npy: the input of the command-line tests."""
    from data_synth import heightfields as hf

    p = tmp_path_factory.mktemp("dem") / "dem.npy"
    np.save(p, hf.fbm(129, seed=1))
    return p
