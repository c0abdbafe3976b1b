import control
import numpy as np
import pytest

import sampledata as sd


@pytest.fixture(scope="session")
def classic():
    """The classic sampled-data benchmark (Fridman 2010, Automatica 46; Liu & Fridman 2012)."""
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5]])
