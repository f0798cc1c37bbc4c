"""A plant that differs from the model: the scaled matrices and their properties."""

import numpy as np
import pytest

from aff.models.vessel.mismatch import PlantScale, congruence, plant_vessel
from aff.models.vessel.presets import ads


def test_a_factor_scales_its_diagonal_entry_and_keeps_the_matrix_symmetric_definite():
    rng = np.random.default_rng(3)
    vessel = ads()
    factors = rng.uniform(0.5, 2.0, size=3)
    scaled = plant_vessel(vessel, PlantScale(tuple(factors), tuple(factors[::-1])))
    for model, plant, s in ((vessel.mass, scaled.mass, factors),
                            (vessel.linear_damping, scaled.linear_damping, factors[::-1])):
        assert np.allclose(np.diag(plant), s * np.diag(model))
        assert np.allclose(plant, np.sqrt(np.outer(s, s)) * model)
        assert np.allclose(plant - plant.T, np.sqrt(np.outer(s, s)) * (model - model.T))
    assert np.linalg.eigvalsh(0.5 * (scaled.mass + scaled.mass.T)).min() > 0.0
    assert np.allclose(scaled.quadratic_damping, np.asarray(vessel.quadratic_damping)
                       * factors[::-1])
    assert np.allclose(scaled.rigid_body_mass + scaled.added_mass, scaled.mass)
    assert "plant: mass x" in scaled.name and scaled.thrusters == vessel.thrusters


def test_the_nominal_plant_is_the_model_itself():
    vessel = ads()
    assert plant_vessel(vessel, PlantScale()) is vessel
    assert np.array_equal(congruence(vessel.mass, (1.0, 1.0, 1.0)), vessel.mass)


@pytest.mark.parametrize("field, value", [("mass", (1.0, 0.0, 1.0)), ("damping", (1.0, 1.0)),
                                          ("mass", (1.0, float("nan"), 1.0))])
def test_a_bad_factor_is_refused(field, value):
    with pytest.raises(ValueError, match=f"PlantScale.{field}"):
        PlantScale(**{field: value})
