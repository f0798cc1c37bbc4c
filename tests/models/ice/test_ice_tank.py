"""The numerical ice tank: the hull's impulses, momentum balance, and the coupled vessel."""

import math

import numpy as np
import pytest

from aff.models.ice.field import IceConditions, IceField, polygon_area
from aff.models.ice.tank import (IceTank, IceTankPlant, TankMaterials, breaking_load, split_polygon,
                                 waterline_polygon)
from aff.models.vessel.dynamics import vessel_interval
from aff.models.vessel.presets import ads

HULL = waterline_polygon(6.67, 1.37, math.radians(45.0))
NO_DRAG = TankMaterials(drag_time=1e12)


def _one_floe_tank(centre, materials=NO_DRAG, size=1.0):
    half = size / 2.0
    square = np.array([[-half, -half], [half, -half], [half, half], [-half, half]]) + centre
    field = IceField((square,), 40.0, 20.0, IceConditions())
    return IceTank(field, HULL, 2535.0, 5900.0, (10.0, 10.0, 0.0), materials, active_range=100.0)


def test_waterline_has_the_stem_angle_and_the_area_of_a_wedge_on_a_rectangle():
    length, beam, angle = 6.67, 1.37, math.radians(45.0)
    bow = beam / 2.0 / math.tan(angle)
    assert polygon_area(HULL) == pytest.approx(beam * (length - bow) + beam * bow / 2.0)
    stem, shoulder = HULL[0], HULL[1]
    side = shoulder - stem
    assert math.atan2(side[1], -side[0]) == pytest.approx(angle)
    assert stem[0] == pytest.approx(length / 2.0) and HULL[:, 0].min() == -length / 2.0


def test_open_water_gives_no_load():
    tank = _one_floe_tank((30.0, 3.0))
    loads = tank.advance((10.0, 10.0, 0.3), (0.2, 0.05, 0.01), 0.01, 200)
    assert np.all(loads == 0.0)


def _cross(r, v):
    return r[0] * v[1] - r[1] * v[0]


@pytest.mark.parametrize("offset", [0.0, 0.45])
def test_hull_impulses_balance_the_floes_momentum_and_angular_momentum(offset):
    """Whatever the engine applies to the floe, the hull's read-out is its opposite.

    Linear momentum over the whole push; angular momentum about the tank
    origin step by step (the engine's position correction moves bodies
    without momentum, so the balance is of each step's impulses): the hull's
    angular impulse about CO plus the moment of its linear impulse at CO
    against the floe's change of spin and of m r x v at its centroid. Without
    friction: Chipmunk applies a contact's impulse at a point on each shape,
    a penetration depth apart, so the friction impulse's moments differ by
    depth x friction (about 1e-5 of the total here).
    """
    tank = _one_floe_tank((14.6, 10.0 + offset),
                          TankMaterials(ice_friction=0.0, hull_friction=0.0, drag_time=1e12))
    floe = next(iter(tank.floes))
    pose, nu, dt = np.array([10.0, 10.0, 0.0]), np.array([0.2, 0.0, 0.0]), 0.01
    impulse, hull_angular, floe_angular = np.zeros(2), 0.0, 0.0
    for _ in range(600):
        velocity, spin = np.array(floe.velocity), floe.angular_velocity
        load = tank.advance(pose, nu, dt, 1)[0]
        world = load[:2] * dt                                # heading 0: body axes = tank axes
        impulse += world
        hull_angular += load[2] * dt + _cross(np.array(tank.hull_body.position), world)
        floe_angular += (floe.moment * (floe.angular_velocity - spin)
                         + floe.mass * _cross(np.array(floe.position),
                                              np.array(floe.velocity) - velocity))
        pose = pose + dt * np.array([nu[0], 0.0, 0.0])
    momentum = floe.mass * np.array(floe.velocity)
    assert np.linalg.norm(momentum) > 1.0                    # the floe was pushed
    np.testing.assert_allclose(impulse, -momentum, rtol=1e-9, atol=1e-9)
    assert hull_angular == pytest.approx(-floe_angular, rel=1e-9, abs=1e-9)
    assert (abs(floe.angular_velocity) > 1e-3) == (offset > 0.0)   # off-centre contact turns it
    assert tank.breaks == 0                # an impact, however sharp in one step, breaks nothing


def test_a_pushed_floe_resists_the_hull_and_drag_slows_it():
    """The load opposes the motion; with water drag the free floe decays at the drag time."""
    drag = TankMaterials(drag_time=5.0)
    tank = _one_floe_tank((14.6, 10.0), drag)
    loads = tank.advance((10.0, 10.0, 0.0), (0.2, 0.0, 0.0), 0.01, 600)
    assert loads[:, 0].min() < 0.0 and loads[:, 0].max() <= 1e-9
    floe = next(iter(tank.floes))
    speed = floe.velocity.length
    tank.advance((0.0 + 5.0, 10.0, 0.0), (0.0, 0.0, 0.0), 0.01, 100)   # hull out of reach
    assert floe.velocity.length == pytest.approx(speed * math.exp(-1.0 / 5.0), rel=1e-6)


def test_held_loads_equal_stage_loads_when_the_load_is_constant():
    vessel, m = ads(), 4
    rng = np.random.default_rng(1)
    eta, nu = rng.normal(size=3), 0.1 * rng.normal(size=3)
    taus, load = 30.0 * rng.normal(size=(3, 2 * m + 1)), 20.0 * rng.normal(size=(3, 1))
    held = vessel_interval(vessel, m, held_loads=True)(eta, nu, taus, np.repeat(load, m, 1), 0.1)
    staged = vessel_interval(vessel, m)(eta, nu, taus, np.repeat(load, 2 * m + 1, 1), 0.1)
    for a, b in zip(held, staged):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-15)


def _drift_into(floe_centre, materials, samples, substeps=2):
    """The ADS drifting at 0.1 m/s, no thrust, towards a 1 m floe; returns (plant, u over time)."""
    vessel = ads()
    tank = _one_floe_tank(floe_centre, materials)
    plant = IceTankPlant(vessel, tank, (10.0, 10.0), 0.02, substeps)
    eta, nu, no_thrust = np.zeros(3), np.array([0.1, 0.0, 0.0]), np.zeros((3, 2 * substeps + 1))
    surge = []
    for k in range(samples):
        eta, nu = plant.advance(k, eta, nu, no_thrust)
        surge.append(nu[0])
    return plant, np.array(surge)


def test_the_coupled_vessel_is_pushed_back_by_the_ice_it_meets():
    """Into a free floe: the floe takes the momentum the vessel loses, against open water."""
    plant, surge = _drift_into((14.0, 10.0), NO_DRAG, 500)
    _, open_water = _drift_into((34.0, 10.0), NO_DRAG, 500)       # the floe out of reach
    loads = plant.loads()
    assert loads.shape == (501, 3) and loads[:, 0].min() < 0.0
    floe = next(iter(plant.tank.floes))
    assert floe.velocity.x > 0.0 and surge[-1] < open_water[-1] - 5e-4      # 3.3 N s less
    # the impulse the vessel took is the floe's momentum
    assert np.sum(loads[:-1, 0]) * 0.02 == pytest.approx(-floe.mass * floe.velocity.x, rel=1e-6)


@pytest.mark.parametrize("substeps", [1, 2, 5])
def test_ice_pinned_against_a_wall_stops_the_vessel_without_a_rebound(substeps):
    """Tank and vessel take each engine step in turn, so a rigid obstacle stops the hull once."""
    wall_side = 40.0 - 0.05 - 0.5 - 0.005                          # floe touching the end wall
    plant, surge = _drift_into((wall_side, 10.0), TankMaterials(rubble_size=2.0, drag_time=1e12),
                               1500, substeps)
    assert surge.min() > -0.01                                    # it stops; it does not bounce
    assert plant.tank.breaks == 0 or plant.tank.rubble > 0


def test_breaking_load_is_the_bending_load_turned_by_the_slope():
    """Force balance on a slope: horizontal F, normal N and friction mu N along the slope."""
    materials = TankMaterials(hull_friction=0.1)
    slope, h = math.radians(45.0), 0.04
    force = breaking_load(materials, h, slope)
    # resolve: N (sin s + mu cos s) = F horizontally, N (cos s - mu sin s) = P vertically
    normal = force / (math.sin(slope) + 0.1 * math.cos(slope))
    assert normal * (math.cos(slope) - 0.1 * math.sin(slope)) == pytest.approx(45.9e3 * h ** 2)
    assert breaking_load(TankMaterials(hull_friction=0.0), h, slope) == pytest.approx(
        45.9e3 * h ** 2)
    with pytest.raises(ValueError, match="jam"):
        breaking_load(TankMaterials(hull_friction=1.5), h, slope)


def test_split_polygon_cuts_a_convex_floe_into_two_that_fill_it():
    rng = np.random.default_rng(4)
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, 7))
    floe = np.column_stack([np.cos(angles), 0.6 * np.sin(angles)])
    centre = floe.mean(axis=0)
    pieces = split_polygon(floe, centre, (math.cos(0.7), math.sin(0.7)))
    assert len(pieces) == 2
    assert sum(polygon_area(p) for p in pieces) == pytest.approx(polygon_area(floe), rel=1e-12)
    normal = np.array([-math.sin(0.7), math.cos(0.7)])
    sides = [np.sign(np.round((p - centre) @ normal, 12)) for p in pieces]
    assert {s[s != 0].max() for s in sides} == {1.0, -1.0}      # one piece on each side
    assert len(split_polygon(floe, centre + 5.0 * normal, (math.cos(0.7), math.sin(0.7)))) == 1


def test_a_floe_held_against_the_wall_by_the_hull_breaks_and_rubble_leaves():
    """The hull pins a floe against the tank's end wall: it breaks until the pieces are rubble."""
    tank = _one_floe_tank((39.3, 10.0), TankMaterials(drag_time=40.0), size=1.2)
    mass = sum(f.mass for f in tank.floes)
    # over 18 s the bow stops 0.3 m short of the wall
    loads = tank.advance((35.2, 10.0, 0.0), (0.05, 0.0, 0.0), 0.01, 1800)
    assert tank.breaks >= 1 and tank.rubble >= 1
    assert sum(f.mass for f in tank.floes) < mass
    assert loads[:, 0].min() < -tank.breaking_load        # it was pinned hard before it broke


def test_floes_beyond_the_active_range_are_held_and_freed_at_rest():
    squares = tuple(np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) + (x, 3.0)
                    for x in (12.0, 30.0))
    field = IceField(squares, 40.0, 20.0, IceConditions())
    tank = IceTank(field, HULL, 2535.0, 5900.0, (10.0, 10.0, 0.0), NO_DRAG, active_range=8.0)
    near, far = sorted(tank.floes, key=lambda floe: floe.position.x)
    near.velocity = (0.1, 0.0)
    tank.advance((10.0, 10.0, 0.0), np.zeros(3), 0.01, 200)     # the zone follows every 2 s
    assert near.body_type == near.DYNAMIC and far.body_type == far.STATIC
    assert near.position.x > 12.0 and far.position.x == 30.0
    tank.advance((31.0, 10.0, 0.0), np.zeros(3), 0.01, 1)       # the hull moves on
    assert near.body_type == near.STATIC and far.body_type == far.DYNAMIC
    assert far.velocity.length == 0.0 and far.mass == pytest.approx(900.0 * 0.04)
    with pytest.raises(ValueError, match="active_range"):
        IceTank(field, HULL, 2535.0, 5900.0, (10.0, 10.0, 0.0), NO_DRAG, active_range=5.0)
