"""A managed-ice field: convex floes of uniform thickness at a chosen concentration (Table 7).

The field is a shrunk Voronoi tessellation of the tank. Seeds are
scattered over the tank (mirrored across its walls, so that every cell is
bounded by them), the cells are relaxed towards equal size (Lloyd's
algorithm), and a cell whose floe would be smaller than the smallest floe
size loses its seed, one larger than the largest gets another, until every
floe is within the sizes asked for. Each cell is then scaled towards its
own centroid by sqrt(c): the floes cover the fraction c of the tank
exactly, and none can overlap, because a convex cell contains its scaled
copy about an interior point and the cells do not overlap.

A floe's size is the side of the square of its area (Table 4 gives sizes as
"0.5 x 0.5 m"). Floes do not break here.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Voronoi


@dataclass(frozen=True)
class IceConditions:
    """The ice of a numerical tank; defaults from Table 7 (model scale)."""

    density: float = 900.0            # [kg/m^3]
    thickness: float = 0.04           # [m]
    concentration: float = 0.85       # area fraction covered by floes
    floe_size: tuple = (0.5, 1.5)     # smallest and largest floe size [m]
    drift_speed: float = 0.047        # [m/s]


@dataclass(frozen=True)
class IceField:
    """Floes in the tank frame: x along the tank [0, length], y across it [0, width] [m]."""

    floes: tuple            # of (k, 2) ndarrays, vertices counter-clockwise [m]
    length: float           # [m]
    width: float            # [m]
    conditions: IceConditions

    def areas(self):
        """Floe areas [m^2]."""
        return np.array([polygon_area(f) for f in self.floes])

    def sizes(self):
        """Floe sizes, sqrt(area) [m]."""
        return np.sqrt(self.areas())

    def concentration(self):
        """Fraction of the tank the floes cover."""
        return float(np.sum(self.areas()) / (self.length * self.width))

    def masses(self):
        """Floe masses [kg]: area times thickness times density."""
        c = self.conditions
        return self.areas() * c.thickness * c.density


def polygon_area(vertices):
    """Signed area of a polygon by the shoelace formula [m^2]; positive counter-clockwise."""
    x, y = np.asarray(vertices, dtype=float).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(vertices):
    """Centroid of a simple polygon [m]."""
    x, y = np.asarray(vertices, dtype=float).T
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = 0.5 * np.sum(cross)
    return np.array([np.sum((x + np.roll(x, -1)) * cross),
                     np.sum((y + np.roll(y, -1)) * cross)]) / (6.0 * area)


def _bounded_cells(seeds, length, width):
    """The Voronoi cells of ``seeds`` clipped to the tank, by mirroring them across its walls."""
    x, y = seeds.T
    mirrored = np.vstack([seeds, np.column_stack([-x, y]), np.column_stack([2 * length - x, y]),
                          np.column_stack([x, -y]), np.column_stack([x, 2 * width - y])])
    diagram = Voronoi(mirrored)
    cells = []
    for index in range(len(seeds)):
        region = diagram.regions[diagram.point_region[index]]
        vertices = diagram.vertices[region]
        centre = vertices.mean(axis=0)
        order = np.argsort(np.arctan2(vertices[:, 1] - centre[1], vertices[:, 0] - centre[0]))
        cells.append(np.clip(vertices[order], [0.0, 0.0], [length, width]))
    return cells


def managed_ice_field(length, width, conditions=IceConditions(), seed=0, relaxations=1,
                      repairs=50):
    """Generate a managed-ice field in a tank of ``length`` x ``width`` [m].

    Parameters
    ----------
    length, width : float
        Tank size [m], each at least twice the largest floe size.
    conditions : IceConditions
    seed : int
        Seed of the field: the same seed gives the same field.
    relaxations : int
        Lloyd iterations towards equal cells before the sizes are repaired.
    repairs : int
        Largest number of rounds of removing and adding seeds.

    Returns
    -------
    IceField

    Raises
    ------
    ValueError
        For conditions that cannot be met (concentration outside (0, 1),
        a size range the tank cannot hold), or a field whose sizes could
        not be repaired within ``repairs`` rounds.
    """
    smallest, largest = conditions.floe_size
    shrink = np.sqrt(conditions.concentration)
    if not 0.0 < conditions.concentration < 1.0:
        raise ValueError(f"concentration: expected a fraction in (0, 1), got "
                         f"{conditions.concentration}")
    if not 0.0 < smallest < largest:
        raise ValueError(f"floe_size: expected 0 < smallest < largest, got {conditions.floe_size}")
    if min(length, width) < 2.0 * largest:
        raise ValueError(f"tank of {length} x {width} m: each side must be at least twice the "
                         f"largest floe size, {largest} m")
    rng = np.random.default_rng(seed)
    mean_cell = ((smallest + largest) / 2.0 / shrink) ** 2
    seeds = rng.uniform([0.0, 0.0], [length, width], (int(round(length * width / mean_cell)), 2))
    for _ in range(relaxations):
        seeds = np.array([polygon_centroid(cell) for cell in _bounded_cells(seeds, length, width)])
    for _ in range(repairs):
        cells = _bounded_cells(seeds, length, width)
        sizes = shrink * np.sqrt([polygon_area(cell) for cell in cells])
        small, large = sizes < smallest, sizes > largest
        if not (small.any() or large.any()):
            break
        keep = seeds[~small]
        extra = [cells[i][np.argmax(np.linalg.norm(cells[i] - seeds[i], axis=1))] * 0.5
                 + seeds[i] * 0.5 for i in np.flatnonzero(large)]
        seeds = np.vstack([keep, *extra]) if extra else keep
    else:
        raise ValueError(f"could not bring every floe within {smallest}-{largest} m in "
                         f"{repairs} rounds; widen the size range")
    floes = tuple(centroid + shrink * (cell - centroid) for cell, centroid in
                  ((cell, polygon_centroid(cell)) for cell in cells))
    return IceField(floes, float(length), float(width), conditions)
