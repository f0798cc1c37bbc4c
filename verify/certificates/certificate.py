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

from aff.design.vessel.closed_loop import error_system
from aff.design.vessel.sampled_loop import SampledLoop, check_sampled
from aff.models.errors import CertificationError
from aff.verify.certificates.lmi import (decay_feasible, decay_rate, delta_form, l2_gain,
                                         lmi_matrix, spectral_decay, ultimate_bound_gain)

MARGIN = 1e-9
"""Eigenvalue margin a certificate's inequalities must keep, after unit-diagonal scaling."""


def scaled_eigenvalues(matrix):
    """Eigenvalues of D X D with D = diag(|X_ii|)^-1/2: the signs of X's, units removed."""
    matrix = 0.5 * (matrix + matrix.T)
    diagonal = np.abs(np.diag(matrix))
    scale = 1.0 / np.sqrt(np.where(diagonal > 0.0, diagonal, 1.0))
    return np.linalg.eigvalsh(matrix * scale[:, None] * scale[None, :])


FORMAT = "aff-certificate/1"

DENSE_RATES = 201
"""Frozen yaw rates at which a sampled certificate's inequalities are also evaluated."""

SAMPLED_VERTEX_COUNTS = (3, 5, 9, 17)
"""Equally spaced vertex yaw rates tried in turn for a sampled certificate, until the
inequalities also hold between the vertices."""


def _frozen_systems(design, thrust_lag, sample_time):
    """r -> ((A, B) nominal, (A, B) full) of the continuous or the sampled loop."""
    if sample_time is None:
        system = error_system(design, thrust_lag)
        return lambda r: tuple(tuple(np.asarray(m) for m in part(r))
                               for part in (system.nominal, system.full))
    loop = SampledLoop(design, sample_time, thrust_lag)
    return lambda r: tuple((part.a, part.b) for part in (loop.nominal(r), loop.full(r)))


def vertex_systems(design, thrust_lag=None, sample_time=None, count=None):
    """The vertex matrices of a design over its envelope |r| <= r_max.

    Parameters
    ----------
    design : aff.design.design_file.Design
    thrust_lag : float, optional
        Certify the loop with first-order thrusters of this time constant [s]
        (see ``aff.design.vessel.closed_loop.error_system``); r = 0 is then a vertex too.
    sample_time : float, optional
        Certify the sampled loop at this controller sample time [s]
        (``aff.design.vessel.sampled_loop``); r = 0 is then a vertex too.
    count : int, optional
        For the sampled loop, the number of equally spaced vertex yaw rates
        (odd; default 3).

    Returns
    -------
    dict
        ``yaw_rates``; ``nominal``: lists ``A`` of A_i of (53) and ``B`` of
        B_i (input eps); ``full``: the same for the loop with its filter,
        input d' or w. B_i is the same at every vertex in continuous time.
    """
    frozen = _frozen_systems(design, thrust_lag, sample_time)
    rates = [-design.r_max, design.r_max] if design.r_max > 0.0 else [0.0]
    if (thrust_lag is not None or sample_time is not None) and design.r_max > 0.0:
        rates = [-design.r_max, 0.0, design.r_max]
        if sample_time is not None and count is not None:
            rates = [float(r) for r in np.linspace(-design.r_max, design.r_max, count)]
    systems = [frozen(r) for r in rates]
    return {"yaw_rates": rates,
            **{kind: {"A": [pair[index][0] for pair in systems],
                      "B": [pair[index][1] for pair in systems]}
               for index, kind in enumerate(("nominal", "full"))}}


def _tracking_output(n):
    return np.hstack([np.eye(6), np.zeros((6, n - 6))])


def _as_lists(matrix):
    return np.asarray(matrix, dtype=float).tolist()


def certify(design, with_actuators=False, sample_time=None, progress=None):
    """Certify an AFF design; return the certificate document.

    ``certified`` is False, with ``reason``, when any LMI is infeasible, a
    solver does not report optimal, or the independent re-check fails, and
    for a law without AFF (the nPID baseline, which has no LMI certificate
    here). With ``with_actuators`` the loop includes the design's thrust lag
    T_t, with ``sample_time`` h [s] it is the sampled loop; a refusal of
    either also reports ``max_gain_scale``: the largest s such that the gains
    s K_1, s K_2 still certify.

    Parameters
    ----------
    design : aff.design.design_file.Design
    with_actuators : bool
    sample_time : float, optional
    progress : callable, optional
        Called with one line saying what is certified, once the design is
        known to be covered.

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
        progress(f"certifying {design.name}: decay rate, ISS and L2 gains, {loop}over "
                 f"|r| <= {design.r_max:g} rad/s ...")
    lag = design.thrust_time_constant if with_actuators else None
    counts = SAMPLED_VERTEX_COUNTS if sample_time is not None and design.r_max > 0.0 else (None,)
    for count in counts:
        document, between = _certify_on(design, lag, sample_time, count)
        if not between:
            break
    return document


def _certify_on(design, lag, sample_time, count):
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
        "sample_time": sample_time, "certified": False,
    }
    try:
        lmis, figures, solvers = _solve_all(vertices, sample_time)
    except CertificationError as refusal:
        document.update(reason=str(refusal), status="not certified")
        if with_actuators or sample_time is not None:
            scale = largest_gain_scale(design, lag, sample_time)
            document["max_gain_scale"] = scale
            loop = " and ".join(part for part in (
                f"thrust lag T_t = {lag:g} s" if lag is not None else "",
                f"sampling at h = {sample_time:g} s" if sample_time is not None else "") if part)
            document["reason"] = (f"with {loop}: {refusal}; the gains "
                                  + (f"certify when scaled by at most {scale:.3g}" if scale
                                     else "do not certify at any scaling tried"))
        return document, False
    document.update(lmis=lmis, **figures)
    document["solver"] = "+".join(sorted(set(s for s, _ in solvers)))
    document["status"] = "optimal"
    # the loop with its filter at a glance: its vertices, its input matrix (at the first
    # vertex; systems holds one per vertex) and the P of its decay LMI
    document["A_vertices"] = document["systems"]["full"]["A_vertices"]
    document["B"] = document["systems"]["full"]["B_vertices"][0]
    document["P"] = lmis[1]["P"]
    valid, reasons, margins = check_certificate(document)
    document["min_eig_margin"] = margins
    between = False
    if valid and count is not None:
        document["dense_check"] = dense_check(document, _frozen_systems(design, lag, sample_time))
        between = document["dense_check"]["largest_scaled_eigenvalue"] >= -MARGIN
        if between:
            valid = False
            reasons.append(f"an inequality fails between the {count} vertices (see dense_check)")
    if valid:
        document["certified"] = True
        document["comparison"] = {
            "decay_rate_ratio": figures["decay_rate_nominal"] / constants.lam,
            "iss_gain_ratio": constants.gamma / figures["iss_gain"]}
    else:
        document["reason"] = "the independent re-check failed: " + "; ".join(reasons)
    return document, between


def largest_gain_scale(design, thrust_lag, sample_time=None, steps=12):
    """Largest s in (0, 1] for which K_1, K_2 scaled by s give a stable, certifiable loop.

    Bisection on s (geometric); the test at each s is that every vertex of
    the loop (with thrusters, or sampled) is stable and the decay LMI at
    rate 0 has a common P. Returns 0 if even s = 2^-steps fails.
    """
    def certifiable(scale):
        scaled = replace(design, k1=scale * design.k1, k2=scale * design.k2)
        vertices = vertex_systems(scaled, thrust_lag, sample_time)["full"]["A"]
        if any(spectral_decay(a, sample_time) <= 0.0 for a in vertices):
            return False
        return decay_feasible(vertices, 0.0, sample_time) is not None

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


def _blocks(lmi, a_vertices, b_vertices, sample_time):
    """The matrices that must be negative definite for one LMI entry, one per vertex."""
    p = np.asarray(lmi["P"], dtype=float)
    f_vertices, g_vertices = delta_form(a_vertices, b_vertices, sample_time)
    c = np.asarray(lmi["C"], dtype=float) if "C" in lmi else None
    for f, g in zip(f_vertices, g_vertices):
        yield lmi_matrix(lmi["kind"], f, p, sample_time, g=g, c=c, rate=lmi.get("rate"),
                         alpha=lmi.get("alpha"), rho=lmi.get("rho"), gain=lmi.get("gain"))


def dense_check(document, frozen, count=DENSE_RATES):
    """The largest scaled eigenvalue of every certified inequality at ``count`` frozen yaw rates.

    ``frozen(r)`` gives the (nominal, full) systems at r. Negative means
    every inequality holds at every rate checked.
    """
    r_max = document["r_max"]
    largest = -math.inf
    for r in np.linspace(-r_max, r_max, count):
        systems = dict(zip(("nominal", "full"), frozen(r)))
        for lmi in document["lmis"]:
            a, b = systems[lmi["system"]]
            for block in _blocks(lmi, [a], [b], document["sample_time"]):
                largest = max(largest, scaled_eigenvalues(block)[-1])
    return {"yaw_rates": count, "largest_scaled_eigenvalue": float(largest)}


def check_certificate(document, design=None):
    """Re-check a certificate with numpy alone.

    Parameters
    ----------
    document : dict
        As written by :func:`certify`.
    design : aff.design.design_file.Design, optional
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
                      [np.asarray(b, dtype=float) for b in entry["B_vertices"]])
               for kind, entry in document["systems"].items()}
    if any(len(a_list) != len(b_list) for a_list, b_list in systems.values()):
        return False, ["the numbers of A and B vertices differ"], {}
    lmis = document["lmis"]
    sample_time = document.get("sample_time")
    if sample_time is not None and not (isinstance(sample_time, (int, float))
                                        and math.isfinite(sample_time) and sample_time > 0.0):
        return False, [f"sample_time: expected a positive number of seconds or null, "
                       f"got {sample_time!r}"], {}
    numbers = [m for a_list, b_list in systems.values() for m in a_list + b_list]
    numbers += [np.asarray(lmi[key], dtype=float) for lmi in lmis
                for key in ("P", "C", "rate", "alpha", "rho", "gain") if key in lmi]
    if not all(np.all(np.isfinite(m)) for m in numbers):
        return False, ["the certificate holds non-finite numbers"], {}
    p_margin, block_margin = math.inf, math.inf
    for index, lmi in enumerate(lmis):
        a_vertices, b_vertices = systems[lmi["system"]]
        p = np.asarray(lmi["P"], dtype=float)
        if not np.allclose(p, p.T, rtol=0.0, atol=1e-12 * np.abs(p).max()):
            reasons.append(f"LMI {index} ({lmi['kind']}): P is not symmetric")
            continue
        smallest = scaled_eigenvalues(p)[0]
        p_margin = min(p_margin, smallest)
        if smallest <= MARGIN:
            reasons.append(f"LMI {index} ({lmi['kind']}): P is not positive definite "
                           f"(scaled smallest eigenvalue {smallest:.3g})")
        for vertex, block in enumerate(_blocks(lmi, a_vertices, b_vertices, sample_time)):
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
    if sample_time is not None and document.get("r_max", 0.0) > 0.0:
        rates = document["yaw_rates"]
        count = len(rates)
        expected = np.linspace(-document["r_max"], document["r_max"], count)
        if count not in SAMPLED_VERTEX_COUNTS or not np.allclose(rates, expected, rtol=0.0,
                                                                  atol=1e-12):
            allowed = " or ".join(map(str, SAMPLED_VERTEX_COUNTS))
            reasons.append(f"a sampled certificate needs {allowed} equally spaced vertex yaw "
                           "rates across the envelope")
    if design is not None:
        if document.get("design_digest") != design.digest:
            reasons.append("the design's digest differs from the certified one")
        else:
            rebuilt = vertex_systems(design, document.get("thrust_time_constant"), sample_time,
                                     len(document["yaw_rates"]))
            for kind in ("nominal", "full"):
                stored_a, stored_b = systems[kind]
                same = (len(stored_a) == len(rebuilt[kind]["A"])
                        and all(np.allclose(x, y, rtol=1e-9, atol=1e-12)
                                for x, y in zip(stored_a, rebuilt[kind]["A"]))
                        and np.allclose(stored_b, rebuilt[kind]["B"], rtol=1e-9, atol=1e-15))
                if not same:
                    reasons.append(f"{kind} vertex matrices differ from the design's")
            if sample_time is not None and document.get("r_max", 0.0) > 0.0 and not reasons:
                frozen = _frozen_systems(design, document.get("thrust_time_constant"),
                                         sample_time)
                worst = dense_check(document, frozen)["largest_scaled_eigenvalue"]
                if worst >= -MARGIN:
                    reasons.append(f"an inequality fails between the vertices (worst scaled "
                                   f"eigenvalue {worst:.3g} over {DENSE_RATES} yaw rates)")
    margins = {"P": p_margin, "lmi": block_margin}
    return not reasons, reasons, margins
