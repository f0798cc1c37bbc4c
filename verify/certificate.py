"""Certificates of an AFF design: LMI figures anyone can re-check with numpy alone.

``certify`` takes the vertex systems of a design (``design.closed_loop``: the
frozen-r error systems at r = -r_max and r = +r_max, exact Jacobians of the
derived dynamics) and solves the LMIs of ``verify.lmi`` for

- the decay rate of the nominal loop (53) and of the loop with its filter,
- the ultimate-bound (ISS) gain from eps (nominal loop) and from d' (with
  the filter) to x~ = (eta~_v, nu~),
- the L2 gain from the same inputs.

The certificate stores every matrix needed to re-check each LMI. ``check``
re-checks it with numpy only: each P is positive definite and each LMI block
negative definite, both by a margin of ``MARGIN`` (far above rounding), and
the stored gains follow from the stored matrices. The eigenvalues are taken
after the symmetric diagonal scaling D X D with D = diag(|X_ii|)^-1/2, a
congruence, which changes no sign but makes the margin independent of the
units of the states (P spans many decades in the user's coordinates). Given
the design, it also rebuilds the vertex matrices and compares them.
"""

import math
from dataclasses import replace

import numpy as np

from design.closed_loop import error_system
from design.vessel_laws import iss_constants
from verify.lmi import NotCertified, decay_feasible, decay_rate, l2_gain, ultimate_bound_gain

MARGIN = 1e-9
"""Eigenvalue margin a certificate's inequalities must keep, after unit-diagonal scaling."""


def scaled_eigenvalues(matrix):
    """Eigenvalues of D X D with D = diag(|X_ii|)^-1/2: the signs of X's, units removed."""
    matrix = 0.5 * (matrix + matrix.T)
    diagonal = np.abs(np.diag(matrix))
    scale = 1.0 / np.sqrt(np.where(diagonal > 0.0, diagonal, 1.0))
    return np.linalg.eigvalsh(matrix * scale[:, None] * scale[None, :])

FORMAT = "aff-certificate/1"


def vertex_systems(design, thrust_lag=None):
    """The vertex matrices of a design over its envelope |r| <= r_max.

    Parameters
    ----------
    design : design.design_file.Design
    thrust_lag : float, optional
        Certify the loop with first-order thrusters of this time constant [s]
        (see ``design.closed_loop.error_system``); r = 0 is then a vertex too.

    Returns
    -------
    dict
        ``yaw_rates``; ``nominal``: A_i of (53) and B (input eps);
        ``full``: A_i of the loop with its filter and E (input d' or w).
    """
    system = error_system(design, thrust_lag)
    rates = [-design.r_max, design.r_max] if design.r_max > 0.0 else [0.0]
    if thrust_lag is not None and design.r_max > 0.0:
        rates = [-design.r_max, 0.0, design.r_max]
    nominal = [system.nominal(r) for r in rates]
    full = [system.full(r) for r in rates]
    return {"yaw_rates": rates,
            "nominal": {"A": [np.asarray(a) for a, _ in nominal], "B": np.asarray(nominal[0][1])},
            "full": {"A": [np.asarray(a) for a, _ in full], "B": np.asarray(full[0][1])}}


def _tracking_output(n):
    return np.hstack([np.eye(6), np.zeros((6, n - 6))])


def _as_lists(matrix):
    return np.asarray(matrix, dtype=float).tolist()


def certify(design, with_actuators=False):
    """Certify a ``prop1``/``prop2`` design; return the certificate document.

    ``certified`` is False, with ``reason``, when any LMI is infeasible, a
    solver does not report optimal, or the independent re-check fails. With
    ``with_actuators`` the loop includes the design's thrust lag T_t, and a
    refusal also reports ``max_gain_scale``: the largest s such that the
    gains s K_1, s K_2 still certify.
    """
    lag = design.thrust_time_constant if with_actuators else None
    vertices = vertex_systems(design, lag)
    constants = iss_constants(design.vessel.mass, design.k1, design.k2, design.law,
                              design.c1, design.c2)
    document = {
        "format": FORMAT, "design": design.name, "design_digest": design.digest,
        "design_source": design.name,   # how to load it again; aff certify stores the path
        "law": design.law, "rejection": design.rejection, "mu": design.mu,
        "r_max": design.r_max, "yaw_rates": vertices["yaw_rates"],
        "systems": {kind: {"A_vertices": [_as_lists(a) for a in vertices[kind]["A"]],
                           "B": _as_lists(vertices[kind]["B"])}
                    for kind in ("nominal", "full")},
        "analytic": {"k": constants.k, "lambda": constants.lam, "gamma": constants.gamma},
        "with_actuators": with_actuators, "thrust_time_constant": lag,
        "certified": False,
    }
    try:
        lmis, figures, solvers = _solve_all(vertices)
    except NotCertified as refusal:
        document.update(reason=str(refusal), status="not certified")
        if with_actuators:
            scale = largest_gain_scale(design, lag)
            document["max_gain_scale"] = scale
            document["reason"] = (f"with thrust lag T_t = {lag:g} s: {refusal}; the gains "
                                  + (f"certify when scaled by at most {scale:.3g}" if scale
                                     else "do not certify at any scaling tried"))
        return document
    document.update(lmis=lmis, **figures)
    document["solver"] = "+".join(sorted(set(s for s, _ in solvers)))
    document["status"] = "optimal"
    document["A_vertices"] = document["systems"]["full"]["A_vertices"]
    document["B"] = document["systems"]["nominal"]["B"]
    document["P"] = lmis[1]["P"]
    valid, reasons, margins = check(document)
    document["min_eig_margin"] = margins
    if valid:
        document["certified"] = True
        document["comparison"] = {
            "decay_rate_ratio": figures["decay_rate_nominal"] / constants.lam,
            "iss_gain_ratio": constants.gamma / figures["iss_gain"]}
    else:
        document["reason"] = "the independent re-check failed: " + "; ".join(reasons)
    return document


def largest_gain_scale(design, thrust_lag, steps=12):
    """Largest s in (0, 1] for which K_1, K_2 scaled by s give a stable, certifiable loop.

    Bisection on s (geometric); the test at each s is that every vertex of
    the loop with thrusters is Hurwitz and the decay LMI at rate 0 has a
    common P. Returns 0 if even s = 2^-steps fails.
    """
    def certifiable(scale):
        scaled = replace(design, k1=scale * design.k1, k2=scale * design.k2)
        vertices = vertex_systems(scaled, thrust_lag)["full"]["A"]
        if any(np.max(np.linalg.eigvals(a).real) >= 0.0 for a in vertices):
            return False
        return decay_feasible(vertices, 0.0) is not None

    low, high = 0.0, 1.0
    if not certifiable(2.0 ** -steps):
        return 0.0
    low = 2.0 ** -steps
    for _ in range(steps):
        middle = math.sqrt(low * high)
        if certifiable(middle):
            low = middle
        else:
            high = middle
    return low


def _solve_all(vertices):
    nominal, full = vertices["nominal"], vertices["full"]
    lmis, solvers = [], []
    decay = {}
    for kind, system in (("nominal", nominal), ("full", full)):
        rate, p, solver, status = decay_rate(system["A"])
        decay[kind] = rate
        solvers.append((solver, status))
        lmis.append({"kind": "decay", "system": kind, "rate": rate, "P": _as_lists(p)})
    gains = {}
    for kind, system in (("nominal", nominal), ("full", full)):
        c = _tracking_output(system["A"][0].shape[0])
        ellipsoid = ultimate_bound_gain(system["A"], system["B"], c, decay[kind])
        l2 = l2_gain(system["A"], system["B"], c)
        solvers += [(ellipsoid["solver"], ellipsoid["status"]), (l2["solver"], l2["status"])]
        gains[kind] = (ellipsoid["gain"], l2["gain"])
        lmis.append({"kind": "ellipsoid", "system": kind, "alpha": ellipsoid["alpha"],
                     "rho": ellipsoid["rho"], "gain": ellipsoid["gain"],
                     "P": _as_lists(ellipsoid["P"]), "C": _as_lists(c)})
        lmis.append({"kind": "l2", "system": kind, "gain": l2["gain"], "P": _as_lists(l2["P"]),
                     "C": _as_lists(c)})
    figures = {"decay_rate": decay["full"], "decay_rate_nominal": decay["nominal"],
               "iss_gain": gains["nominal"][0], "l2_gain": gains["nominal"][1],
               "iss_gain_d_dot": gains["full"][0], "l2_gain_d_dot": gains["full"][1]}
    return lmis, figures, solvers


def _blocks(lmi, a_vertices, b):
    """The matrices that must be negative definite for one LMI entry, one per vertex."""
    p = np.asarray(lmi["P"])
    for a in a_vertices:
        if lmi["kind"] == "decay":
            yield a.T @ p + p @ a + 2.0 * lmi["rate"] * p
        elif lmi["kind"] == "ellipsoid":
            m = b.shape[1]
            yield np.block([[a.T @ p + p @ a + lmi["alpha"] * p, p @ b],
                            [b.T @ p, -lmi["alpha"] * lmi["rho"] * np.eye(m)]])
        else:
            c = np.asarray(lmi["C"])
            yield np.block([[a.T @ p + p @ a + c.T @ c, p @ b],
                            [b.T @ p, -lmi["gain"] ** 2 * np.eye(b.shape[1])]])


def check(document, design=None):
    """Re-check a certificate with numpy alone.

    Parameters
    ----------
    document : dict
        As written by :func:`certify`.
    design : design.design_file.Design, optional
        If given, its digest must match and its vertex matrices (rebuilt with
        CasADi, no solver) must equal the stored ones.

    Returns
    -------
    valid : bool
    reasons : list of str
        What failed.
    margins : dict
        The smallest scaled eigenvalue margin of the P's and of the LMI blocks.
    """
    try:
        return _check(document, design)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError,
            np.linalg.LinAlgError) as error:
        return False, [f"malformed certificate: {type(error).__name__}: {error}"], {}


def _check(document, design):
    reasons = []
    systems = {kind: ([np.asarray(a, dtype=float) for a in entry["A_vertices"]],
                      np.asarray(entry["B"], dtype=float))
               for kind, entry in document["systems"].items()}
    lmis = document["lmis"]
    numbers = [m for a_list, b in systems.values() for m in a_list + [b]]
    numbers += [np.asarray(lmi[key], dtype=float) for lmi in lmis
                for key in ("P", "C", "rate", "alpha", "rho", "gain") if key in lmi]
    if not all(np.all(np.isfinite(m)) for m in numbers):
        return False, ["the certificate holds non-finite numbers"], {}
    p_margin, block_margin = math.inf, math.inf
    for index, lmi in enumerate(lmis):
        a_vertices, b = systems[lmi["system"]]
        p = np.asarray(lmi["P"], dtype=float)
        if not np.allclose(p, p.T, rtol=0.0, atol=1e-12 * np.abs(p).max()):
            reasons.append(f"LMI {index} ({lmi['kind']}): P is not symmetric")
            continue
        smallest = scaled_eigenvalues(p)[0]
        p_margin = min(p_margin, smallest)
        if smallest <= MARGIN:
            reasons.append(f"LMI {index} ({lmi['kind']}): P is not positive definite "
                           f"(scaled smallest eigenvalue {smallest:.3g})")
        for vertex, block in enumerate(_blocks(lmi, a_vertices, b)):
            largest = scaled_eigenvalues(block)[-1]
            block_margin = min(block_margin, -largest)
            if largest >= -MARGIN:
                reasons.append(f"LMI {index} ({lmi['kind']}, {lmi['system']}, vertex {vertex}): "
                               f"not negative definite (scaled largest eigenvalue {largest:.3g})")
        if lmi["kind"] == "ellipsoid":
            c = np.asarray(lmi["C"])
            bound = math.sqrt(lmi["rho"] * np.linalg.eigvalsh(c @ np.linalg.inv(p) @ c.T)[-1])
            if bound > lmi["gain"]:
                reasons.append(f"LMI {index}: the stated gain {lmi['gain']:.6g} is below what "
                               f"P implies ({bound:.6g})")
    stated = {"decay_rate": ("decay", "full", "rate"), "decay_rate_nominal":
              ("decay", "nominal", "rate"), "iss_gain": ("ellipsoid", "nominal", "gain"),
              "l2_gain": ("l2", "nominal", "gain"), "iss_gain_d_dot": ("ellipsoid", "full", "gain"),
              "l2_gain_d_dot": ("l2", "full", "gain")}
    for figure, (kind, system, key) in stated.items():
        entries = [lmi[key] for lmi in lmis if lmi["kind"] == kind and lmi["system"] == system]
        if not entries or document.get(figure) != entries[0]:
            reasons.append(f"{figure}: does not match its LMI")
    if design is not None:
        if document.get("design_digest") != design.digest:
            reasons.append("the design's digest differs from the certified one")
        else:
            rebuilt = vertex_systems(design, document.get("thrust_time_constant"))
            for kind in ("nominal", "full"):
                stored_a, stored_b = systems[kind]
                same = (len(stored_a) == len(rebuilt[kind]["A"])
                        and all(np.allclose(x, y, rtol=1e-9, atol=1e-12)
                                for x, y in zip(stored_a, rebuilt[kind]["A"]))
                        and np.allclose(stored_b, rebuilt[kind]["B"], rtol=1e-9, atol=1e-15))
                if not same:
                    reasons.append(f"{kind} vertex matrices differ from the design's")
    margins = {"P": p_margin, "lmi": block_margin}
    return not reasons, reasons, margins
