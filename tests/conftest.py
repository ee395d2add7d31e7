"""Shared test helpers."""

import pytest

from avic_drake.metrics import SegmentMetrics


@pytest.fixture
def make_segment():
    """Builds a SegmentMetrics with plausible values; keyword arguments override them."""

    def make(**changes) -> SegmentMetrics:
        values = dict(
            start=0.0,
            end=1.0,
            desired_force=5.0,
            initial_force=0.0,
            rise_time=0.1,
            settled=True,
            settling_time=0.2,
            overshoot=0.5,
            steady_state_error=0.01,
            iae=0.3,
        )
        return SegmentMetrics(**{**values, **changes})

    return make
