"""The pinhole camera's relations, against their definitions."""

import pytest

from earlybird.model.camera import altitude_for, footprint_at, ground_sampling_cm, highest_altitude


def test_footprint_and_altitude_are_inverse_and_exact_for_round_numbers():
    assert footprint_at(60.0, 13.2, 8.8) == 90.0  # not 89.99999999999999
    for altitude in (12.5, 60.0, 121.0):
        assert altitude_for(footprint_at(altitude, 13.2, 8.8), 13.2, 8.8) == pytest.approx(
            altitude, abs=1e-5)


def test_the_highest_altitude_keeps_the_resolution_and_is_rounded_down():
    # 90 m across 4000 px at 60 m: 2.25 cm a pixel; at most 2 cm: 60 x 2 / 2.25 = 53.33 m
    gsd = ground_sampling_cm(footprint_at(60.0, 13.2, 8.8), 4000)
    assert gsd == pytest.approx(2.25)
    top = highest_altitude(60.0, gsd, 2.0)
    assert top == 53.3 and ground_sampling_cm(footprint_at(top, 13.2, 8.8), 4000) <= 2.0
