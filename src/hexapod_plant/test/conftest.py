import pytest

import hexapod_kinematics as hk


@pytest.fixture(scope="session")
def geom():
    return hk.Geometry()


@pytest.fixture(scope="session")
def inertia():
    return hk.PlatformInertia()
