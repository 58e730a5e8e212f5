"""Shared fixtures/helpers for hexapod_control tests."""
import numpy as np
from hypothesis import settings

#: Fixed-seed hypothesis settings used by every property test of this package.
PROPERTY = settings(derandomize=True, deadline=None, max_examples=200)


def sensors(x, P1, P2, F, Ps=2e6, **kw):
    from hexapod_control import LegSensors
    f = lambda a: np.broadcast_to(np.asarray(a, float), (6,)).copy()  # noqa: E731
    return LegSensors(f(x), f(P1), f(P2), f(F), Ps, **{k: (None if v is None else f(v)) for k, v in kw.items()})


def reference(x, v=0.0, a=0.0, j=0.0):
    from hexapod_control import LegReference
    f = lambda a_: np.broadcast_to(np.asarray(a_, float), (6,)).copy()  # noqa: E731
    return LegReference(f(x), f(v), f(a), f(j))
