"""The managed-ice field: Table 7 concentration and sizes, no overlaps, reproducible."""

from dataclasses import replace

import numpy as np
import pytest

from aff.models.ice.field import IceConditions, managed_ice_field, polygon_area, polygon_centroid

LENGTH, WIDTH = 30.0, 10.0


@pytest.fixture(scope="module")
def field():
    return managed_ice_field(LENGTH, WIDTH, seed=3)


def _inside(points, floe):
    """Which points lie inside a counter-clockwise convex polygon (all edge cross products >= 0)."""
    edges = np.roll(floe, -1, axis=0) - floe
    relative = points[:, None, :] - floe[None, :, :]
    cross = edges[None, :, 0] * relative[:, :, 1] - edges[None, :, 1] * relative[:, :, 0]
    return np.all(cross >= 0.0, axis=1)


def test_floes_cover_the_concentration_without_overlapping(field):
    """Counted by sampling points, independently of the shoelace areas."""
    points = np.random.default_rng(0).uniform([0.0, 0.0], [LENGTH, WIDTH], (40000, 2))
    cover = np.zeros(len(points), dtype=int)
    for floe in field.floes:
        low, high = floe.min(axis=0), floe.max(axis=0)
        near = np.flatnonzero(np.all((points >= low) & (points <= high), axis=1))
        cover[near] += _inside(points[near], floe)
    assert cover.max() == 1                              # no point in two floes
    assert abs(np.mean(cover) - 0.85) < 0.01             # 3 sigma of sampling is 0.005
    assert field.concentration() == pytest.approx(0.85, abs=1e-12)


def test_floes_are_convex_counter_clockwise_in_the_tank_and_within_the_sizes(field):
    smallest, largest = IceConditions().floe_size
    assert np.all((field.sizes() >= smallest) & (field.sizes() <= largest))
    for floe in field.floes:
        assert polygon_area(floe) > 0.0
        edges = np.roll(floe, -1, axis=0) - floe
        turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] \
            - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        assert np.all(turns >= -1e-12)
        assert np.all(floe >= 0.0) and np.all(floe <= [LENGTH, WIDTH])
    # sizes spread over the range, not one size
    assert np.percentile(field.sizes(), 90) - np.percentile(field.sizes(), 10) > 0.3


def test_masses_follow_table_7(field):
    assert IceConditions().thickness == 0.04 and IceConditions().density == 900.0
    np.testing.assert_allclose(field.masses(), field.areas() * 0.04 * 900.0)


def test_the_seed_makes_the_field():
    first, again = (managed_ice_field(LENGTH, WIDTH, seed=5) for _ in range(2))
    other = managed_ice_field(LENGTH, WIDTH, seed=6)
    assert all(np.array_equal(a, b) for a, b in zip(first.floes, again.floes))
    assert len(first.floes) != len(other.floes) or not all(
        np.array_equal(a, b) for a, b in zip(first.floes, other.floes))


def test_shoelace_area_and_centroid_of_a_known_triangle():
    triangle = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 6.0]])
    assert polygon_area(triangle) == pytest.approx(9.0)
    assert polygon_area(triangle[::-1]) == pytest.approx(-9.0)
    np.testing.assert_allclose(polygon_centroid(triangle), [1.0, 2.0])


@pytest.mark.parametrize("conditions, message", [
    (replace(IceConditions(), concentration=1.0), "concentration"),
    (replace(IceConditions(), floe_size=(1.5, 0.5)), "floe_size"),
])
def test_impossible_conditions_are_refused(conditions, message):
    with pytest.raises(ValueError, match=message):
        managed_ice_field(LENGTH, WIDTH, conditions)
    with pytest.raises(ValueError, match="at least twice"):
        managed_ice_field(2.0, WIDTH)
