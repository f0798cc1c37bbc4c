"""Certificates of an AFF design: LMI figures anyone can re-check with numpy alone.

``certify`` takes the vertex systems of a design (``aff.design.vessel.closed_loop``: the
frozen-r error systems at r = -r_max and r = +r_max, exact Jacobians of the
derived dynamics) and solves the LMIs of ``aff.verify.certificates.lmi`` for

- the decay rate of the nominal loop (53) and of the loop with its filter,
- the ultimate-bound (ISS) gain from eps (nominal loop) and from d' (with
  the filter) to x~ = (eta~_v, nu~),
- the L2 gain from the same inputs.

With a sample time h the same figures are certified for the sampled loop
(``aff.design.vessel.sampled_loop``: the controller as it runs, once per sample, with
the acceleration one sample late), by the discrete-time LMIs of
``aff.verify.certificates.lmi``. Its matrices are not affine in r, so the vertices are
equally spaced yaw rates, -r_max, 0, +r_max first: the LMIs, affine in the
matrices, hold on the chords between them, and ``certify`` also evaluates
every inequality at 201 frozen yaw rates across the envelope
(``dense_check``). Where the curve of matrices leaves its chords by more
than the margin, an inequality fails there, and ``certify`` tries again on
5, 9 and 17 vertices. A common P for every frozen r also covers any r_k
that changes from sample to sample, since the decrease of V holds at each
step whatever r_k is.

Over a design's ``[uncertainty]`` box (``aff.design.vessel.uncertainty``) the vertices
are every corner of the box at every vertex yaw rate. In continuous time the
loop is affine in the box's parameters, so the corners suffice; the sampled
loop's matrices are exponentials, I + h A + O(h^2), so only nearly so, and
the ``dense_check`` then evaluates every inequality at 201 yaw rates on a grid
of nine plants of the box (27 with a lag range), as it checks the yaw rates
between the vertices.

The certificate stores every matrix needed to re-check each LMI, and is
re-checked before it is handed out by ``aff.verify.certificates.recheck``,
with numpy alone, as anyone can re-check it.
"""

import math
from dataclasses import replace

import numpy as np

from aff.design.vessel.sampled_loop import check_sampled
from aff.models.errors import CertificationError
from aff.verify.certificates.inequalities import MARGIN, spectral_decay
from aff.verify.certificates.lmi import (SOLVERS, decay_feasible, decay_rate, l2_gain,
                                         solvers_tried, ultimate_bound_gain)
from aff.verify.certificates.recheck import (FORMAT, SAMPLED_VERTEX_COUNTS, box_corners,
                                             box_statement, check_certificate, design_dense_check,
                                             needs_dense_check, vertex_systems)


def _tracking_output(n):
    return np.hstack([np.eye(6), np.zeros((6, n - 6))])


def _as_lists(matrix):
    return np.asarray(matrix, dtype=float).tolist()


def certify(design, with_actuators=False, sample_time=None, progress=None, name_scale=True):
    """Certify an AFF design; return the certificate document.

    ``certified`` is False, with ``reason``, when any LMI is infeasible, a
    solver does not report optimal, or the independent re-check fails, and
    for a law without AFF (the nPID baseline, which has no LMI certificate
    here). With ``with_actuators`` the loop includes the design's thrust lag
    T_t, with ``sample_time`` h [s] it is the sampled loop; a refusal of
    either also reports ``max_gain_scale``: a scale s at which the gains
    s K_1, s K_2 certify, near the largest, and ``stability_gain_scale``,
    beyond which no scale can (:func:`largest_gain_scale`).

    Parameters
    ----------
    design : aff.design.design_file.Design
    with_actuators : bool
    sample_time : float, optional
    progress : callable, optional
        Called with one line saying what is certified, once the design is
        known to be covered.
    name_scale : bool
        With a refusal, search for the gain scale that certifies (seconds of
        certificates); False skips it (a caller that only asks yes or no).

    Raises
    ------
    DesignError
        If the sampled loop is asked for a filter it does not cover.
    """
    if not design.law_family.feedforward:
        return {"certified": False, "design": design.name, "law": design.law,
                "reason": "certificates cover the AFF laws of Propositions 1-2; the "
                          f"{design.law} baseline has no LMI certificate here"}
    if sample_time is not None:
        check_sampled(design)
    if progress is not None:
        loop = f"sampled at h = {sample_time:g} s, " if sample_time else ""
        box = (f" and {len(box_corners(design, 0.0 if with_actuators else None))} corners of "
               "its [uncertainty] box" if design.uncertainty else "")
        progress(f"certifying {design.name}: decay rate, ISS and L2 gains, {loop}over "
                 f"|r| <= {design.r_max:g} rad/s{box} ...")
    lag = design.thrust_time_constant if with_actuators else None
    return _certificate(design, lag, sample_time, name_scale)


def _certificate(design, lag, sample_time, name_scale=True):
    """The certificate on the fewest vertices (``SAMPLED_VERTEX_COUNTS``) that also hold
    between them; a refusal names the gain scale that certifies if ``name_scale``."""
    counts = SAMPLED_VERTEX_COUNTS if sample_time is not None and design.r_max > 0.0 else (None,)
    for count in counts:
        document, between = _certify_on(design, lag, sample_time, count, name_scale)
        if not between:
            break
    return document


def _certify_on(design, lag, sample_time, count, name_scale):
    """The certificate on ``count`` vertices; True with it if it fails between them only."""
    with_actuators = lag is not None
    vertices = vertex_systems(design, lag, sample_time, count)
    constants = design.law_family.iss_constants(design)
    document = {
        "format": FORMAT, "design": design.name, "design_digest": design.digest,
        "design_source": design.name,   # how to load it again; aff certify stores the path
        "law": design.law, "rejection": design.rejection, "mu": design.mu,
        "r_max": design.r_max, "yaw_rates": vertices["yaw_rates"],
        "systems": {kind: {"A_vertices": [_as_lists(a) for a in vertices[kind]["A"]],
                           "B_vertices": [_as_lists(b) for b in vertices[kind]["B"]]}
                    for kind in ("nominal", "full")},
        "analytic": {"k": constants.k, "lambda": constants.lam, "gamma": constants.gamma},
        "with_actuators": with_actuators, "thrust_time_constant": lag,
        "sample_time": sample_time, "uncertainty": box_statement(design, lag),
        "certified": False,
    }
    try:
        lmis, figures, solvers = _solve_all(vertices, sample_time)
    except CertificationError as refusal:
        box = design.uncertainty
        document.update(reason=(f"over the [uncertainty] box (mass +-{box.mass:g}, damping "
                                f"+-{box.damping:g}): " if box else "") + str(refusal),
                        status="not certified")
        if name_scale and (with_actuators or sample_time is not None):
            scale, edge = largest_gain_scale(design, lag, sample_time)
            document.update(max_gain_scale=scale, stability_gain_scale=edge)
            lags = design.uncertainty.lags(lag) if design.uncertainty and lag else [lag]
            loop = " and ".join(part for part in (
                (f"thrust lag T_t = {lag:g} s" if len(lags) == 1 else
                 f"thrust lag {lags[0]:g} to {lags[-1]:g} s") if lag is not None else "",
                f"sampling at h = {sample_time:g} s" if sample_time is not None else "") if part)
            document["reason"] = (f"with {loop}: {document['reason']}; the gains "
                                  + (f"certify when scaled by {scale:.3g}" if scale
                                     else "do not certify at any scaling tried")
                                  + (f" (beyond {edge:.3g} no common Lyapunov function exists)"
                                     if edge else ""))
        return document, False
    document.update(lmis=lmis, **figures)
    document["solver"] = "+".join(sorted(set(s for s, _ in solvers)))
    document["status"] = "optimal"
    # the loop with its filter at a glance: its vertices, its input matrix (at the first
    # vertex; systems holds one per vertex) and the P of its decay LMI
    document["A_vertices"] = document["systems"]["full"]["A_vertices"]
    document["B"] = document["systems"]["full"]["B_vertices"][0]
    document["P"] = lmis[1]["P"]
    document["certified"] = True                     # what it states, until the re-check
    valid, reasons, margins = check_certificate(document)
    document["min_eig_margin"] = margins
    between = False
    if valid and needs_dense_check(design, sample_time):
        document["dense_check"] = design_dense_check(document, design, lag, sample_time)
        if document["dense_check"]["largest_scaled_eigenvalue"] >= -MARGIN:
            valid = False
            between = count is not None     # more yaw-rate vertices may mend a sampled loop
            reasons.append(f"an inequality fails between the {len(vertices['yaw_rates'])} "
                           "vertex yaw rates" + (" or inside the box" if design.uncertainty
                                                 else "") + " (see dense_check)")
    document["certified"] = valid
    if valid:
        document["comparison"] = {
            "decay_rate_ratio": figures["decay_rate_nominal"] / constants.lam,
            "iss_gain_ratio": constants.gamma / figures["iss_gain"]}
    else:
        document["reason"] = "the independent re-check failed: " + "; ".join(reasons)
    return document, between


SCALE_STEP = 0.95
"""Factor by which :func:`largest_gain_scale` lowers a scale whose whole certificate fails."""

SCALE_TRIES = 6
"""Scales :func:`largest_gain_scale` certifies in full, from 0.95 of the edge down to 0.95^6 of
it, before it gives up."""


def largest_gain_scale(design, thrust_lag, sample_time=None, steps=12):
    """(s, edge): K_1, K_2 scaled by s certify (0 if none was found), and by more than edge
    they cannot.

    First a bisection on s (geometric) for the largest s at which every
    vertex of the loop (with thrusters, or sampled) is stable and the decay
    LMI at rate 0 has a common P, by Clarabel alone: where it does not
    settle, the answer is no, and the bisection errs towards a smaller s
    (SCS's fallback would spend seconds at such a scale, near the edge of
    feasibility). That edge is stability with a common Lyapunov function,
    not yet a certificate: the decay rate and the gains need room inside
    it (at the edge itself no positive decay rate is left). So the whole
    certificate is then made, by Clarabel alone, at ``SCALE_STEP`` times the
    edge, and s lowered by that factor until it certifies, at most
    ``SCALE_TRIES`` times: the scale returned is one whose certificate
    holds; the edge is the bisection's (a certificate needs a common P, so
    none exists beyond it). s is 0 if even 2^-steps fails the first test
    (the edge is then 0 too), or no scale tried certifies.
    """
    def scaled(scale):
        return replace(design, k1=scale * design.k1, k2=scale * design.k2)

    def certifiable(scale):
        vertices = vertex_systems(scaled(scale), thrust_lag, sample_time)["full"]["A"]
        if any(spectral_decay(a, sample_time) <= 0.0 for a in vertices):
            return False
        with solvers_tried(SOLVERS[:1]):
            return decay_feasible(vertices, 0.0, sample_time) is not None

    low, high = 0.0, 1.0
    if not certifiable(2.0 ** -steps):
        return 0.0, 0.0
    low = 2.0 ** -steps
    for _ in range(steps):
        middle = math.sqrt(low * high)
        if certifiable(middle):
            low = middle
        else:
            high = middle
    with solvers_tried(SOLVERS[:1]):          # near the edge SCS would spend seconds a solve
        for tried in range(1, SCALE_TRIES + 1):
            scale = low * SCALE_STEP ** tried
            if _certificate(scaled(scale), thrust_lag, sample_time,
                            name_scale=False)["certified"]:
                return scale, low
    return 0.0, low


def _solve_all(vertices, sample_time):
    nominal, full = vertices["nominal"], vertices["full"]
    lmis, solvers = [], []
    decay = {}
    for kind, system in (("nominal", nominal), ("full", full)):
        rate, p, solver, status = decay_rate(system["A"], sample_time=sample_time)
        decay[kind] = rate
        solvers.append((solver, status))
        lmis.append({"kind": "decay", "system": kind, "rate": rate, "P": _as_lists(p)})
    gains = {}
    for kind, system in (("nominal", nominal), ("full", full)):
        c = _tracking_output(system["A"][0].shape[0])
        ellipsoid = ultimate_bound_gain(system["A"], system["B"], c, decay[kind],
                                        sample_time=sample_time)
        l2 = l2_gain(system["A"], system["B"], c, sample_time=sample_time)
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
