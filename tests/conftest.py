import os

if os.environ.get("PYTEST_XDIST_WORKER"):  # one worker per core: a thread each, or BLAS oversubscribes the cores
    for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(_name, "1")

import control  # noqa: E402
import threadpoolctl  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import sampledata as sd  # noqa: E402

# The tests' own linear algebra too (a library loaded before the variables were read keeps its threads)
if os.environ.get("PYTEST_XDIST_WORKER"):
    threadpoolctl.threadpool_limits(1, user_api="blas")


@pytest.fixture(scope="session")
def classic():
    """The classic sampled-data benchmark (Fridman 2010, Automatica 46; Liu & Fridman 2012)."""
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5]])
