"""Shared test configuration."""

from __future__ import annotations

import os

import matplotlib
from hypothesis import HealthCheck, settings

matplotlib.use("Agg")

settings.register_profile(
    "aeroftc", deadline=None, max_examples=60,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile("ci", parent=settings.get_profile("aeroftc"), derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "aeroftc")
