"""Fixtures of the hexapod_bringup tests: the source directory on ``sys.path`` when the
package is not installed (the plan tests need no ROS)."""
from __future__ import annotations

import importlib.util
import pathlib
import sys

if importlib.util.find_spec('hexapod_bringup') is None:
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
