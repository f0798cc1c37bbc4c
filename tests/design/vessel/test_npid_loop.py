"""The nPID loop at rest with a plant that is not the model, against the controller's own code."""

import casadi as ca
import numpy as np
import pytest

from aff.design.design_file import load_design
from aff.design.vessel.closed_loop import npid_matrix
from aff.design.vessel.npid import npid_law, observer_rates
from aff.models.vessel.dynamics import vessel_dynamics
from aff.models.vessel.mismatch import PlantScale, plant_vessel


def _finite_difference_matrix(design, plant, step=1e-6):
    """The Jacobian, by central differences, of the loop the controller's CasADi pieces make
    with the plant's dynamics, in (eta, nu, int e, eta_hat, nu_hat, b_hat), at rest."""
    gains, vessel = design.npid, design.vessel
    x = ca.SX.sym("x", 18)
    eta, nu, integral, eta_hat, nu_hat, b_hat = (x[3 * k:3 * k + 3] for k in range(6))
    tau = npid_law(gains, eta_hat, nu_hat, ca.DM.zeros(3), integral)
    eta_rate, nu_rate = vessel_dynamics(plant_vessel(vessel, plant))(eta, nu, tau,
                                                                       ca.DM.zeros(3))
    estimate_rates = observer_rates(gains, vessel.mass, vessel.linear_damping, eta_hat, nu_hat,
                                    b_hat, eta, tau)
    rate = ca.Function("rate", [x], [ca.vertcat(eta_rate, nu_rate, eta_hat, *estimate_rates)])
    columns = []
    for k in range(18):
        shift = np.zeros(18)
        shift[k] = step
        columns.append((np.asarray(rate(shift)) - np.asarray(rate(-shift))).ravel() / (2 * step))
    return np.column_stack(columns)


@pytest.mark.parametrize("plant", [PlantScale(), PlantScale((1.4, 0.7, 1.3), (0.5, 2.0, 1.5)),
                                   PlantScale((0.3,) * 3, (3.0,) * 3)])
def test_the_npid_matrix_is_the_controllers_loop_in_error_coordinates(plant):
    """(eta, nu, int e, e_eta, e_nu, e_b) = T (eta, nu, int e, eta_hat, nu_hat, b_hat) with
    e = true - estimate and the load b = 0: the matrix is T J T^-1 of the finite differences
    (the eigenvalues are no test: the observer's triple pole moves by the cube root of an
    error)."""
    design = load_design("ads-npid")
    transform = np.eye(18)
    transform[9:15, :6] = np.eye(6)
    transform[9:18, 9:18] = -np.eye(9)
    expected = transform @ _finite_difference_matrix(design, plant) @ np.linalg.inv(transform)
    found = npid_matrix(design, plant)
    assert np.abs(found - expected).max() < 1e-6 * np.abs(expected).max()
    coupling = np.abs(found[12:15, :9]).max()      # the observer's error sees the vessel's
    assert coupling > 1e-3 if not plant.nominal else coupling == 0.0
