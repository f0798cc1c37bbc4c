"""A 2-D numerical ice tank on the Chipmunk rigid-body engine (through pymunk).

The tank holds the floes of a ``aff.models.ice.field.IceField`` as rigid
polygons, its four walls, and the vessel's waterline as one more polygon.
The vessel's motion is not the engine's: it stays the 3-DOF model of
``aff.models.vessel.dynamics`` (full M with added mass, damping). At every engine step the
hull body is put at the vessel's pose with the vessel's velocity, the engine
resolves the contacts, and the velocity change of the hull body is read back
as the impulse the ice gave it. Divided by the step, and turned into the body
frame with the moment about CO, that is the ice load d(t) of eq. (18b) over
the step: the true load, known exactly, against which the estimate Delta is
judged.

The hull body carries the vessel's rigid-body mass and yaw inertia about CO
(its centre of gravity at CO: the small x_g of M_RB is left out here), so a
floe meets the inertia of the hull it hits; the impulse is read from the
velocity change as J = m (v+ - v), L = I_z (r+ - r), which sums every contact
of the step, the warm-started ones included. Added mass does not enter the
contact (it is the 3-DOF model's), a simplification of the same order as
leaving out the floes' own added mass.

Water drag on the floes is linear, Chipmunk's space damping: a floe's
velocity (and spin) decays with the time constant ``drag_time``. For a floe
of size b, draft t rho_i / rho_w and form drag 1/2 rho_w C_d (draft b) v^2,
the linear drag of equal force at the drift speed v0 (the secant) gives the
time constant 2 b / (C_d v0): about 40 s for b = 1 m, C_d = 1 and
v0 = 0.047 m/s (Table 7), the default.
Friction coefficients combine as a product in Chipmunk; the shapes'
coefficients are chosen so that the ice-ice, ice-hull and ice-wall products
are those asked for. Collisions are inelastic.

Floes break. Rigid floes at 85 % in a walled tank jam against a hull that
pushes through them, where real ice bends down along the sloped hull and
fails. A floe that the hull keeps pushing harder than the bending load of
:func:`breaking_load` splits in two, and pieces smaller than a rubble size
leave the tank (they go under the hull, which a 2-D tank cannot show).
Floes do not raft or submerge whole, and ice-ice contacts away from the hull
do not break floes.

Coordinates: the tank frame is NED-like, x along the tank and y across it,
and the heading psi is the rotation angle of the hull in that plane, so the
engine's rotation by psi is R(psi) of eq. (18a).
"""

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from aff.models.buffered_function import BufferedFunction
from aff.models.ice.field import IceField, polygon_area, polygon_centroid
from aff.models.vessel.dynamics import vessel_interval

SHORTEST_EDGE = 0.01
"""Shortest edge of a floe in the engine [m]; shorter edges are merged away."""

HULL, FLOE, WALL = 1, 2, 3
"""Collision types of the tank's shapes."""

ZONE_UPDATE = 2.0
"""How often the active zone follows the hull [s] (at 0.047 m/s, every 9.4 cm)."""


@dataclass(frozen=True)
class TankMaterials:
    """Contact, breaking and drag parameters of the tank."""

    ice_friction: float = 0.35        # ice-ice Coulomb coefficient
    hull_friction: float = 0.10       # ice-hull (painted model hull)
    wall_friction: float = 0.30       # ice-tank wall
    drag_time: float = 40.0           # e-folding time of a free floe's velocity [s]
    flexural_strength: float = 45.9e3  # sigma_f [Pa] (Table 7)
    breaking_coefficient: float = 1.0  # c of the bending load c sigma_f h^2
    breaking_time: float = 0.2        # a push must last about this long to break a floe [s]
    rubble_size: float = 0.25         # pieces smaller than this [m] go under the hull
    contact_radius: float = 0.005     # rounding of every polygon's corners [m]

    def __post_init__(self):
        for name in ("ice_friction", "hull_friction", "wall_friction"):
            if not 0.0 <= getattr(self, name) <= 2.0:
                raise ValueError(f"{name}: expected a friction coefficient in [0, 2], got "
                                 f"{getattr(self, name)}")
        for name, unit in (("drag_time", "s"), ("flexural_strength", "Pa"),
                           ("breaking_coefficient", ""), ("breaking_time", "s"),
                           ("rubble_size", "m")):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: expected > 0 {unit}, got {getattr(self, name)}")
        if not 0.0 <= self.contact_radius < 0.1:
            raise ValueError(f"contact_radius: expected 0 to 0.1 m, got {self.contact_radius}")


def breaking_load(materials, thickness, slope):
    """Horizontal hull force [N] at which a floe fails in bending against a sloped hull.

    The floe fails when the vertical force on its edge reaches the bending
    load P = c sigma_f h^2 (the classical scaling of an edge-loaded floating
    plate, with an order-one coefficient c). A hull side sloped at ``slope``
    to the horizontal, with friction mu, turns a horizontal push F into the
    vertical force P = F (cos(slope) - mu sin(slope)) / (sin(slope) + mu cos(slope)).

    Parameters
    ----------
    materials : TankMaterials
    thickness : float
        Ice thickness h [m].
    slope : float
        Stem and frame angle to the horizontal [rad], in (0, pi/2); 45 deg for
        the ADS (Table 2).
    """
    mu = materials.hull_friction
    bending = materials.breaking_coefficient * materials.flexural_strength * thickness ** 2
    lift = (math.cos(slope) - mu * math.sin(slope)) / (math.sin(slope) + mu * math.cos(slope))
    if lift <= 0.0:
        raise ValueError(f"hull: a slope of {math.degrees(slope):g} deg with friction {mu:g} "
                         "cannot bend the ice (the floe would jam)")
    return bending / lift


def without_short_edges(vertices, shortest):
    """Drop the vertices closer than ``shortest`` [m] to the last kept one, of a convex polygon.

    Edges of a millimetre, which a Voronoi cell or a cut can leave, are
    degenerate features for the contact solver (near-parallel normals); a
    corner of a convex polygon can go at the cost of a sliver of area.
    """
    vertices = np.asarray(vertices, dtype=float)
    kept = [vertices[0]]
    for vertex in vertices[1:]:
        if np.linalg.norm(vertex - kept[-1]) >= shortest:
            kept.append(vertex)
    while len(kept) > 1 and np.linalg.norm(kept[-1] - kept[0]) < shortest:
        kept.pop()
    return np.array(kept)


def split_polygon(vertices, point, direction):
    """Cut a convex polygon by the line through ``point`` along ``direction``.

    Returns
    -------
    tuple of (k, 2) ndarray
        The pieces left and right of the line that have an area (one or two).
    """
    vertices = np.asarray(vertices, dtype=float)
    normal = np.array([-direction[1], direction[0]])
    side = (vertices - point) @ normal
    left, right = [], []
    for i, (here, there) in enumerate(zip(vertices, np.roll(vertices, -1, axis=0))):
        a, b = side[i], side[(i + 1) % len(vertices)]
        (left if a >= 0.0 else right).append(here)
        if (a >= 0.0) != (b >= 0.0):
            crossing = here + (there - here) * (a / (a - b))
            left.append(crossing)
            right.append(crossing)
    return tuple(np.array(piece) for piece in (left, right)
                 if len(piece) >= 3 and abs(polygon_area(np.array(piece))) > 1e-12)


def waterline_polygon(length, beam, stem_angle):
    """The waterline of a hull with a wedge bow, a parallel body and a square stern.

    Parameters
    ----------
    length : float
        Length in the waterline [m]; CO is at its middle.
    beam : float
        Breadth [m].
    stem_angle : float
        Angle between the bow's sides and the centre line at the waterline
        [rad], in (0, pi/2). Table 2's 45 deg stem angle is the stem's slope
        in profile; a waterline needs an entrance angle, taken equal to it.

    Returns
    -------
    (5, 2) ndarray
        Vertices in the body frame, counter-clockwise from the stem [m].
    """
    if not (length > 0.0 and beam > 0.0 and 0.0 < stem_angle < math.pi / 2):
        raise ValueError(f"hull: expected length > 0, beam > 0 and a stem angle in (0, 90) "
                         f"deg, got {length}, {beam}, {math.degrees(stem_angle):g} deg")
    half, bow = length / 2.0, beam / 2.0 / math.tan(stem_angle)
    if bow >= length:
        raise ValueError(f"hull: a bow of {bow:g} m does not fit a length of {length:g} m")
    b = beam / 2.0
    return np.array([[half, 0.0], [half - bow, b], [-half, b], [-half, -b], [half - bow, -b]])


class IceTank:
    """The floes, the walls and the hull in a Chipmunk space.

    A floe pressed against the hull harder than :func:`breaking_load` (for
    longer than about ``materials.breaking_time``) breaks in two along the
    line of the push through its centroid (the radial crack of a floe loaded
    at its edge), and a piece smaller than
    ``materials.rubble_size`` is taken out: rubble that the sloped hull
    pushes under the water, where a 2-D tank cannot follow it. Breaking is
    what keeps 85 % ice from jamming rigid floes against the hull and walls.

    Parameters
    ----------
    field : aff.models.ice.field.IceField
    hull : (k, 2) array_like
        Convex waterline polygon in the body frame about CO [m].
    mass : float
        Rigid-body mass of the vessel [kg].
    yaw_inertia : float
        Rigid-body yaw inertia about CO [kg m^2].
    start : (3,) array_like
        The hull's pose (x, y, psi) in the tank at the start [m, m, rad]; floes
        that reach within ``clearance`` of the hull there are taken out.
    materials : TankMaterials
    clearance : float
        Open water kept around the hull at the start [m].
    slope : float
        Stem and frame angle of the hull to the horizontal [rad] (Table 2: 45 deg).
    active_range : float
        Floes farther than this along the tank from CO are held still [m]; see
        :meth:`update_active_zone`.
    """

    def __init__(self, field: IceField, hull, mass, yaw_inertia, start,
                 materials=TankMaterials(), clearance=0.05, slope=math.radians(45.0),
                 active_range=10.0):
        reach = float(np.max(np.abs(np.asarray(hull, dtype=float)[:, 0])))
        if not active_range >= reach + 2.0 * field.conditions.floe_size[1]:
            raise ValueError(f"active_range: {active_range:g} m does not clear the hull "
                             f"({reach:g} m from CO) by two of the largest floes")
        self.active_range, self._since_update = float(active_range), math.inf
        self.materials, self.field = materials, field
        self.mass, self.yaw_inertia = float(mass), float(yaw_inertia)
        self.breaking_load = breaking_load(materials, field.conditions.thickness, slope)
        self.breaks, self.rubble = 0, 0
        self._pressing = {}      # floe -> low-passed hull force on it (x, y) [N]
        space = pymunk.Space()
        space.damping = math.exp(-1.0 / materials.drag_time)
        space.iterations = 10
        # no sleeping: Chipmunk 7 can loop for ever flood-filling sleeping groups
        # (slembcke/Chipmunk2D#233, #260); the active zone keeps the work bounded instead
        space.sleep_time_threshold = math.inf
        self.space = space
        self._ice_friction = math.sqrt(materials.ice_friction)
        self._density = field.conditions.density * field.conditions.thickness

        body = pymunk.Body(self.mass, self.yaw_inertia)
        body.velocity_func = _no_velocity_update
        shape = pymunk.Poly(body, [tuple(v) for v in np.asarray(hull, dtype=float)],
                            radius=materials.contact_radius)
        shape.friction = self._scaled_friction(materials.hull_friction)
        shape.collision_type = HULL
        space.add(body, shape)
        self.hull_body, self.hull_shape = body, shape
        self.set_pose(start, np.zeros(3))

        self.floes = {}          # floe bodies, as an ordered set (a run must not depend on ids)
        for vertices in field.floes:
            self._add_floe(np.asarray(vertices, dtype=float), (0.0, 0.0), 0.0)
        probe = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        probe.position, probe.angle = body.position, body.angle
        keep_out = pymunk.Poly(probe, shape.get_vertices(),
                               radius=materials.contact_radius + clearance)
        for hit in space.shape_query(keep_out):
            if hit.shape.collision_type == FLOE:
                self._remove_floe(hit.shape.body)
        for a, b in (((0, 0), (field.length, 0)), ((field.length, 0), (field.length, field.width)),
                     ((field.length, field.width), (0, field.width)), ((0, field.width), (0, 0))):
            wall = pymunk.Segment(space.static_body, a, b, 0.05)
            wall.friction = self._scaled_friction(materials.wall_friction)
            wall.collision_type = WALL
            space.add(wall)

    def _scaled_friction(self, pair):
        """A shape's coefficient that gives ``pair`` against ice (Chipmunk multiplies them).

        With frictionless ice (``ice_friction = 0``) every contact is frictionless.
        """
        return pair / self._ice_friction if self._ice_friction > 0.0 else 0.0

    def _add_floe(self, vertices, velocity, spin):
        """A floe with world ``vertices`` moving with ``velocity`` at its centroid and ``spin``.

        Returns
        -------
        bool
            False if, without its short edges, the polygon is no floe (fewer
            than three corners, or a mean thickness 2 area / perimeter below
            the shortest edge) and was left out.
        """
        vertices = without_short_edges(vertices, SHORTEST_EDGE)
        if len(vertices) < 3:
            return False
        area = polygon_area(vertices)
        if 2.0 * area / np.sum(np.linalg.norm(np.roll(vertices, -1, axis=0) - vertices, axis=1)) \
                < SHORTEST_EDGE:
            return False
        floe, centre = pymunk.Body(), polygon_centroid(vertices)
        floe.position = tuple(centre)                   # the body's origin at its centroid
        shape = pymunk.Poly(floe, [tuple(v) for v in vertices - centre],
                            radius=self.materials.contact_radius)
        shape.mass = self._density * area                      # without the rounding radius
        shape.friction, shape.collision_type = self._ice_friction, FLOE
        self.space.add(floe, shape)
        floe.velocity, floe.angular_velocity = tuple(velocity), spin
        self.floes[floe] = None
        return True

    def _remove_floe(self, floe):
        self.space.remove(floe, *floe.shapes)
        del self.floes[floe]

    def _break(self, floe, direction):
        """Split ``floe`` along ``direction`` through its centroid; drop rubble-sized pieces."""
        shape = next(iter(floe.shapes))
        world = np.array([tuple(floe.local_to_world(v)) for v in shape.get_vertices()])
        centre = np.array(tuple(floe.position))
        velocity, spin = np.array(tuple(floe.velocity)), floe.angular_velocity
        self._remove_floe(floe)
        self.breaks += 1
        for piece in split_polygon(world, centre, direction):
            offset = polygon_centroid(piece) - centre
            if not (math.sqrt(polygon_area(piece)) >= self.materials.rubble_size and
                    self._add_floe(piece, velocity + spin * np.array([-offset[1], offset[0]]),
                                   spin)):
                self.rubble += 1

    def _overloaded(self, dt):
        """Floes the hull has pushed harder than the breaking load, and the push's direction.

        The hull's force on each floe it touches is low-passed with the time
        constant ``materials.breaking_time``: an impact, which the engine
        resolves within one step, does not break a floe; a push held against
        it does.
        """
        keep = math.exp(-dt / self.materials.breaking_time)
        gain, limit = (1.0 - keep) / dt, self.breaking_load ** 2
        hull, floes, before = self.hull_shape, self.floes, self._pressing
        pressing, found = {}, []

        def press(arbiter):
            a, b = arbiter.shapes
            floe = b.body if a is hull else a.body
            if floe not in floes:
                return
            impulse = arbiter.total_impulse
            fx, fy = before.get(floe, (0.0, 0.0))
            force = (keep * fx + gain * impulse.x, keep * fy + gain * impulse.y)
            pressing[floe] = force
            if force[0] ** 2 + force[1] ** 2 > limit:
                found.append((floe, force))

        self.hull_body.each_arbiter(press)
        for floe, (fx, fy) in before.items():      # a push that chatters still adds up
            if floe not in pressing and floe in floes and fx * fx + fy * fy > 1e-6 * limit:
                pressing[floe] = (keep * fx, keep * fy)
        self._pressing = pressing
        return found

    def update_active_zone(self):
        """Hold still the floes more than ``active_range`` along the tank from CO; free the rest.

        The ice far ahead and far behind the hull is the rest of the ice
        cover, which a 2-D tank without ridging or rafting would otherwise
        shove ahead as one plug (every floe stays in contact with the next).
        Held floes are static bodies: the active ones meet them as a fixed
        ice edge; a floe freed again starts at rest.
        """
        x = self.hull_body.position.x
        for floe in self.floes:
            far = abs(floe.position.x - x) > self.active_range
            if far and floe.body_type == pymunk.Body.DYNAMIC:
                floe.velocity, floe.angular_velocity = (0.0, 0.0), 0.0
                floe.body_type = pymunk.Body.STATIC
            elif not far and floe.body_type == pymunk.Body.STATIC:
                floe.body_type = pymunk.Body.DYNAMIC
                floe.velocity, floe.angular_velocity = (0.0, 0.0), 0.0
        self._since_update = 0.0

    def set_pose(self, pose, nu):
        """Put the hull at ``pose`` (x, y, psi) moving with the body velocity ``nu`` (u, v, r)."""
        x, y, psi = pose
        c, s = math.cos(psi), math.sin(psi)
        body = self.hull_body
        body.position = (float(x), float(y))
        body.angle = float(psi)
        body.velocity = (c * nu[0] - s * nu[1], s * nu[0] + c * nu[1])
        body.angular_velocity = float(nu[2])
        self.space.reindex_shapes_for_body(body)

    def advance(self, pose, nu, dt, steps):
        """Advance the tank by ``steps`` steps of ``dt``, the hull moving with ``nu`` from ``pose``.

        Parameters
        ----------
        pose : (3,) array_like
            Hull pose (x, y, psi) in the tank at the start [m, m, rad].
        nu : (3,) array_like
            Body velocity (u, v, r) [m/s, m/s, rad/s], held over the steps.
        dt : float
            Engine step [s].
        steps : int

        Returns
        -------
        (steps, 3) ndarray
            Mean ice load over each step in the body frame, (X, Y, N) [N, N, N m],
            the moment about CO.
        """
        self.set_pose(pose, nu)
        if self._since_update >= ZONE_UPDATE:
            self.update_active_zone()
        self._since_update += steps * dt
        body, loads = self.hull_body, np.empty((steps, 3))
        u, v, r = float(nu[0]), float(nu[1]), float(nu[2])
        for j in range(steps):
            c, s = math.cos(body.angle), math.sin(body.angle)
            vx, vy = c * u - s * v, s * u + c * v
            body.velocity, body.angular_velocity = (vx, vy), r
            self.space.step(dt)
            after = body.velocity
            fx, fy = self.mass * (after.x - vx) / dt, self.mass * (after.y - vy) / dt
            loads[j] = (c * fx + s * fy, -s * fx + c * fy,
                        self.yaw_inertia * (body.angular_velocity - r) / dt)
            for floe, direction in self._overloaded(dt):
                self._break(floe, direction)
        return loads

    def floe_poses(self):
        """(n, 3) centroids and rotation angles of the floes [m, m, rad]."""
        return np.array([(b.position.x, b.position.y, b.angle) for b in self.floes]).reshape(-1, 3)


def _no_velocity_update(body, gravity, damping, dt):
    """The hull's velocity is the vessel model's: no drag or gravity from the engine."""


class IceTankPlant:
    """The 3-DOF vessel of eq. (18) moving through an ice tank.

    Every sample h is split into ``substeps`` steps, and tank and vessel
    take them in turn: the tank takes the hull at the vessel's pose and
    velocity and returns the mean ice load of the step, then one RK4 step of
    eq. (18) carries the vessel over it under that load and the thrust at its
    stage times. (Taking all the engine steps first, from the sample's
    velocity, would hit pinned ice once per step with the full velocity and
    bounce the vessel back.) The NED origin of the run is the point
    ``origin`` (x, y) of the tank; headings agree.

    Parameters
    ----------
    vessel : aff.models.vessel.dynamics.Vessel
    tank : IceTank
    origin : (2,) array_like
        Where the run's NED origin lies in the tank [m].
    sample_time : float
        h [s].
    substeps : int
        Engine (and RK4) steps per sample.
    """

    def __init__(self, vessel, tank, origin, sample_time, substeps):
        self.tank, self.h, self.substeps = tank, float(sample_time), int(substeps)
        self.offset = np.array([origin[0], origin[1], 0.0], dtype=float)
        self.step = BufferedFunction(vessel_interval(vessel, 1, held_loads=True))
        self._now = np.zeros(3)
        self._sample_loads = []

    def load_now(self, k):
        """The ice load of the latest engine step [N, N, N m] (zero before the first)."""
        return self._now

    def advance(self, k, eta, nu, tau_stages):
        """(eta, nu) one sample on; the sample's mean ice load is kept for :meth:`loads`.

        Raises
        ------
        FloatingPointError
            If the vessel's state is no longer finite (the engine cannot take it).
        """
        dt, total = self.h / self.substeps, np.zeros(3)
        for j in range(self.substeps):
            if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(nu))):
                raise FloatingPointError("the vessel's state is no longer finite")
            load = self.tank.advance(eta + self.offset, nu, dt, 1)[0]
            eta, nu = self.step(eta, nu, tau_stages[:, 2 * j:2 * j + 3], load[:, None], dt)
            total += load
        self._now = load
        self._sample_loads.append(total / self.substeps)
        return eta, nu

    def loads(self):
        """(n + 1, 3) mean ice load over each sample (the last one repeated) [N, N, N m]."""
        loads = np.array(self._sample_loads).reshape(-1, 3)
        return np.vstack([loads, loads[-1:]]) if len(loads) else np.zeros((1, 3))
