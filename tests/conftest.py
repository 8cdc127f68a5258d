import os

import matplotlib
import numpy as np
import pytest
from hypothesis import HealthCheck, settings

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# deterministic property tests (same examples on every run and every xdist worker)
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")


@pytest.fixture(scope="session")
def paper():
    from hopfcochlea import Cochlea

    return Cochlea.paper()


@pytest.fixture(scope="session")
def fig3_hb(paper):
    from hopfcochlea.experiments import fig3

    return fig3.compute(paper, np.arange(30.0, 101.0, 1.0))


def relerr(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b) / np.abs(b))
