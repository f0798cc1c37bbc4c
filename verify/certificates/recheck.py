"""Re-checking a certificate with numpy alone, and the vertex systems it is checked on.

A certificate (``aff.verify.certificates.certificate``) stores every matrix needed
to re-check each LMI. :func:`check_certificate` re-checks it without a
solver: each P is positive definite and each LMI block negative definite,
both by a margin of ``MARGIN`` (far above rounding) after the unit-removing
scaling of ``aff.verify.certificates.inequalities``, and the stored gains follow
from the stored matrices. Given the design, it also rebuilds the vertex
matrices (:func:`vertex_systems`, CasADi's exact Jacobians) and compares
them, and the envelope it states (``r_max`` and the vertex ``yaw_rates``) must
be the design's, at which the matrices are rebuilt; for a sampled certificate
it evaluates every inequality at 201 frozen yaw rates across the envelope
(:func:`dense_check`). Without the design, the envelope is a claim the stored
matrices cannot confirm; ``aff check-certificate`` says so.

Every field of a certificate is either re-derived or provenance, never taken
on trust; ``FIELDS`` says, per field, how it is checked (``aff
check-certificate`` and the README list the same). A field that is neither
would be a claim nobody re-checks, and the tests refuse certificates with
one.
"""

import math

import numpy as np

from aff.design.vessel.closed_loop import error_system
from aff.design.vessel.uncertainty import BOX_GRID
from aff.models.file_format import FileFormat, Key, Table
from aff.models.vessel.mismatch import PlantScale
from aff.verify.certificates.inequalities import MARGIN, delta_form, lmi_matrix, scaled_eigenvalues

FORMAT = "aff-certificate/1"

SYSTEM_FORMAT = "aff-system-certificate/1"
"""The format of a certificate of a user's polytopic system (``aff.verify.certificates.polytope``):
no design, one family of vertices ``systems["user"]``, its output matrix ``C``."""

DENSE_RATES = 201
"""Frozen yaw rates at which a sampled certificate's inequalities are also evaluated."""

SAMPLED_VERTEX_COUNTS = (3, 5, 9, 17)
"""Equally spaced vertex yaw rates tried in turn for a sampled certificate, until the
inequalities also hold between the vertices."""

FIELDS = {
    "format": "must be aff-certificate/1",
    "design": "with the design: its name",
    "design_digest": "with the design: its digest (and then every claim below about it)",
    "design_source": "provenance: where check-certificate loads the design from",
    "law": "with the design: its law", "rejection": "with the design: its rejection filter",
    "mu": "with the design: its mu",
    "r_max": "with the design: its envelope",
    "yaw_rates": "sampled: 3, 5, 9 or 17 rates equally spaced over [-r_max, r_max]; with the "
                 "design: the vertices its envelope gives",
    "systems": "with the design: every vertex matrix, rebuilt at yaw_rates with sample_time "
               "and thrust_time_constant",
    "analytic": "with the design: the paper's constants k, lambda and gamma, recomputed",
    "with_actuators": "must say whether thrust_time_constant is given",
    "thrust_time_constant": "null or a positive number; with the design: its thrust lag",
    "sample_time": "null or a positive number (the matrices are rebuilt at it)",
    "certified": "must be true", "status": "must be optimal",
    "solver": "provenance: the solvers that solved the LMIs (which are re-checked instead)",
    "lmis": "each P symmetric and positive definite, each block negative definite at every "
            "vertex, by the margin after scaling; an ellipsoid's gain no less than its P "
            "implies; each gain's output C the tracking error x~ = (eta~_v, nu~)",
    "decay_rate": "equal to its LMI's", "decay_rate_nominal": "equal to its LMI's",
    "iss_gain": "equal to its LMI's", "iss_gain_d_dot": "equal to its LMI's",
    "l2_gain": "equal to its LMI's", "l2_gain_d_dot": "equal to its LMI's",
    "A_vertices": "equal to systems' full A_vertices", "B": "equal to systems' first full B",
    "P": "equal to the full loop's decay LMI's P",
    "min_eig_margin": "recomputed from the P's and the LMI blocks",
    "comparison": "recomputed from the stated figures and analytic",
    "dense_check": "sampled, with the design: recomputed at 201 frozen yaw rates; over a box, "
                   "with the design: recomputed on its grid of plants at 21 yaw rates (201 "
                   "sampled)",
    "uncertainty": "null, or with the design: its [uncertainty] box and the corners the "
                   "vertex matrices are rebuilt at",
}
"""How :func:`check_certificate` checks each field of a certificate ("with the design": when
the certified design is given; a refusal's ``reason`` and gain scales make it INVALID)."""

SYSTEM_FIELDS = {
    "format": f"must be {SYSTEM_FORMAT}",
    "name": "provenance: what the user called the system",
    "systems": "user: the vertex matrices every LMI is checked at (the certificate holds on "
               "their convex hull)",
    "C": "the output every gain is stated for; each gain LMI's C must equal it",
    "sample_time": "null or a positive number (the vertices are then discrete-time)",
    "certified": "must be true", "status": "must be optimal",
    "solver": FIELDS["solver"],
    "lmis": "each P symmetric and positive definite, each block negative definite at every "
            "vertex, by the margin after scaling; an ellipsoid's gain no less than its P "
            "implies",
    "decay_rate": "equal to its LMI's", "iss_gain": "equal to its LMI's",
    "l2_gain": "equal to its LMI's",
    "min_eig_margin": FIELDS["min_eig_margin"],
}
"""How :func:`check_certificate` checks each field of a system certificate."""

_MEANINGS = {
    "format": ("string", "the format and its version"),
    "design": ("string", "the certified design's name"),
    "design_digest": ("string", "SHA-256 of the design document"),
    "design_source": ("string", "the design's preset name or file"),
    "law": ("string", "the nominal law"), "rejection": ("string", "the rejection filter"),
    "mu": ("number", "the filter gain [1/s]"), "r_max": ("number", "the yaw-rate bound [rad/s]"),
    "yaw_rates": ("list", "the vertex yaw rates [rad/s]"),
    "systems": ("object", "per system (nominal, full) the vertex matrices A_vertices and "
                "B_vertices"),
    "analytic": ("object", "the paper's k, lambda, gamma"),
    "with_actuators": ("bool", "whether the loop has the thrust lag"),
    "thrust_time_constant": ("number or null", "T_t [s]"),
    "sample_time": ("number or null", "h [s] of the sampled loop"),
    "certified": ("bool", "whether every claim holds"), "status": ("string", "the solves' status"),
    "solver": ("string", "the solvers used"),
    "lmis": ("list", "the LMIs: kind (decay, ellipsoid, l2), system, P, and its figures"),
    "decay_rate": ("number", "certified decay rate of the full loop [1/s]"),
    "decay_rate_nominal": ("number", "of the nominal loop [1/s]"),
    "iss_gain": ("number", "ultimate bound of |x~| per unit sup|d'| (nominal loop)"),
    "iss_gain_d_dot": ("number", "the same for the full loop"),
    "l2_gain": ("number", "L2 gain to x~ (nominal loop)"),
    "l2_gain_d_dot": ("number", "the same for the full loop"),
    "A_vertices": ("list", "the full loop's vertex matrices"),
    "B": ("matrix", "its input matrix at the first vertex"),
    "P": ("matrix", "its decay LMI's P"),
    "min_eig_margin": ("object", "the smallest eigenvalue margins found by the re-check"),
    "comparison": ("object", "the certified figures over the paper's analytic ones"),
    "dense_check": ("object", "a sampled loop's inequalities at 201 frozen yaw rates, or a "
                    "box's on a grid of its plants"),
    "uncertainty": ("object or null", "the box of plants certified (mass, damping, "
                    "thrust_time_constant) and its corners")}
"""The type and meaning of each certificate field (``CERTIFICATE_FORMAT``)."""

CERTIFICATE_FORMAT = FileFormat("certificate", (
    "What `aff certify` writes and `aff check-certificate FILE` re-checks "
    f"(`verify/certificates/recheck.py`), JSON, format {FORMAT}. The allowed column says how "
    "each field is re-checked; a field not listed makes the certificate INVALID. A "
    "certificate of a user's system (`aff certify-system`) has the format "
    f"{SYSTEM_FORMAT} and the fields " + ", ".join(f"`{name}`" for name in SYSTEM_FIELDS)
    + " (`C`: the output every gain is stated for)."), (
    Table("", "The fields.", tuple(
        Key(name, _MEANINGS[name][0], "-", "-", check, _MEANINGS[name][1])
        for name, check in FIELDS.items())),
))
"""The certificate, field by field (``aff.models.file_format``)."""

_STATED_FIGURES = {
    FORMAT: {"decay_rate": ("decay", "full", "rate"), "decay_rate_nominal":
             ("decay", "nominal", "rate"), "iss_gain": ("ellipsoid", "nominal", "gain"),
             "l2_gain": ("l2", "nominal", "gain"), "iss_gain_d_dot": ("ellipsoid", "full", "gain"),
             "l2_gain_d_dot": ("l2", "full", "gain")},
    SYSTEM_FORMAT: {"decay_rate": ("decay", "user", "rate"),
                    "iss_gain": ("ellipsoid", "user", "gain"), "l2_gain": ("l2", "user", "gain")}}
"""Per format, each stated figure and the (kind, system, key) of the LMI it repeats."""


def frozen_systems(design, thrust_lag, sample_time, plant=None):
    """r -> ((A, B) nominal, (A, B) full) of the continuous or the sampled loop, driving the
    vessel ``plant`` makes of the model (None: the model; see ``SampledLoop`` for what a
    plant given changes in the sampled loop's state)."""
    if sample_time is None:
        system = error_system(design, thrust_lag, plant or PlantScale())
        return lambda r: tuple(tuple(np.asarray(m) for m in part(r))
                               for part in (system.nominal, system.full))
    from aff.design.vessel.sampled_loop import SampledLoop  # scipy.linalg: sampled loops only

    loop = SampledLoop(design, sample_time, thrust_lag, plant)
    return lambda r: tuple((part.a, part.b) for part in loop.systems(r))


def box_corners(design, thrust_lag):
    """The (plant, thrust lag) pairs a certificate holds at: the corners of the design's
    [uncertainty] box (``aff.design.vessel.uncertainty``), or (None: the model) alone."""
    box = design.uncertainty
    if box is None:
        return [(None, thrust_lag)]
    lags = box.lags(thrust_lag) if thrust_lag is not None else [None]
    return [(plant, lag) for plant in box.plants() for lag in lags]


def box_statement(design, thrust_lag):
    """The ``uncertainty`` a certificate states: the box and its corners (None without one)."""
    if design.uncertainty is None:
        return None
    stated = design.uncertainty.describe()
    if thrust_lag is None:                    # no lag in the loop: its range is not certified
        stated["thrust_time_constant"] = None
    return {**stated,
            "corners": [{"mass_scale": plant.mass[0], "damping_scale": plant.damping[0],
                         "thrust_time_constant": lag}
                        for plant, lag in box_corners(design, thrust_lag)]}


BOX_DENSE_RATES = 21
"""Frozen yaw rates of the dense check at each plant of a box's grid, in continuous time (where
the loop is piecewise affine in r: the rates check the plants between the corners); a sampled
loop's are ``DENSE_RATES``, as without a box."""


def needs_dense_check(design, sample_time):
    """Whether a certificate of the design has a ``dense_check``: over a box, or sampled (with
    an envelope; its matrices are not affine in r)."""
    return design.uncertainty is not None or (sample_time is not None and design.r_max > 0.0)


def design_dense_check(document, design, thrust_lag, sample_time):
    """The largest scaled eigenvalue of every certified inequality between the vertices:
    negative means every inequality holds there too.

    Sampled, at ``DENSE_RATES`` frozen yaw rates across the envelope; over an [uncertainty]
    box, at each plant of a grid of it (``BOX_GRID`` of each range: corners, mid-edges,
    centre), at ``BOX_DENSE_RATES`` rates in continuous time.
    """
    box = design.uncertainty
    if box is None:
        return dense_check(document, frozen_systems(design, thrust_lag, sample_time))
    rates = DENSE_RATES if sample_time is not None else BOX_DENSE_RATES
    lags = box.lags(thrust_lag, BOX_GRID) if thrust_lag is not None else [None]
    plants = [(plant, lag) for plant in box.plants(BOX_GRID) for lag in lags]
    worst = max(dense_check(document, frozen_systems(design, lag, sample_time, plant),
                            rates)["largest_scaled_eigenvalue"] for plant, lag in plants)
    return {"yaw_rates": rates, "plants": len(plants), "largest_scaled_eigenvalue": worst}


def vertex_systems(design, thrust_lag=None, sample_time=None, count=None):
    """The vertex matrices of a design over its envelope |r| <= r_max.

    Parameters
    ----------
    design : aff.design.design_file.Design
    thrust_lag : float, optional
        Certify the loop with first-order thrusters of this time constant [s]
        (see ``aff.design.vessel.closed_loop.error_system``); r = 0 is then a vertex too,
        as it is over an [uncertainty] box (the plant's quadratic damping, which the
        model's rho does not cancel, adds a term in |r|).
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
        input d' or w. B_i is the same at every vertex of one plant in continuous time.
        With an [uncertainty] box the vertices are every corner of
        :func:`box_corners` (outer) at every yaw rate (inner).
    """
    rates = [-design.r_max, design.r_max] if design.r_max > 0.0 else [0.0]
    kinked = thrust_lag is not None or sample_time is not None or design.uncertainty is not None
    if kinked and design.r_max > 0.0:
        rates = [-design.r_max, 0.0, design.r_max]
        if sample_time is not None and count is not None:
            rates = [float(r) for r in np.linspace(-design.r_max, design.r_max, count)]
    systems = []
    for plant, lag in box_corners(design, thrust_lag):       # the model alone without a box
        frozen = frozen_systems(design, lag, sample_time, plant)
        systems += [frozen(r) for r in rates]
    return {"yaw_rates": rates,
            **{kind: {"A": [pair[index][0] for pair in systems],
                      "B": [pair[index][1] for pair in systems]}
               for index, kind in enumerate(("nominal", "full"))}}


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
    systems = [frozen(r) for r in np.linspace(-r_max, r_max, count)]
    stacks = {kind: tuple(np.array([pair[index][part] for pair in systems]) for part in (0, 1))
              for index, kind in enumerate(("nominal", "full"))}
    largest = -math.inf
    for lmi in document["lmis"]:
        a, b = stacks[lmi["system"]]
        for blocks in _blocks(lmi, [a], [b], document["sample_time"]):   # all rates at once
            eigenvalues = scaled_eigenvalues(blocks)[:, -1]
            largest = max(largest, float(eigenvalues.max()) if np.isfinite(eigenvalues).all()
                          else math.inf)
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
        with np.errstate(all="ignore"):     # an overflow gives inf or NaN, which fail below
            return _check(document, design)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError, OverflowError,
            np.linalg.LinAlgError) as error:
        return False, [f"malformed certificate: {type(error).__name__}: {error}"], {}


def _check(document, design):
    if not isinstance(document, dict):
        raise TypeError(f"a certificate is a JSON object, not a {type(document).__name__}")
    system = document.get("format") == SYSTEM_FORMAT
    unknown = sorted(set(map(str, document)) - set(SYSTEM_FIELDS if system else FIELDS))
    if unknown:
        return False, [f"{', '.join(unknown)}: not a field of a certificate (a refusal, or a "
                       "claim nothing re-checks)"], {}
    reasons = []
    systems = {kind: ([np.asarray(a, dtype=float) for a in entry["A_vertices"]],
                      [np.asarray(b, dtype=float) for b in entry["B_vertices"]])
               for kind, entry in document["systems"].items()}
    if any(len(a_list) != len(b_list) for a_list, b_list in systems.values()):
        return False, ["the numbers of A and B vertices differ"], {}
    lmis = document["lmis"]
    sample_time = document.get("sample_time")
    if sample_time is not None and not (_is_number(sample_time)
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
        if not smallest > MARGIN:                        # NaN (an overflow) fails too
            reasons.append(f"LMI {index} ({lmi['kind']}): P is not positive definite "
                           f"(scaled smallest eigenvalue {smallest:.3g})")
        for vertex, block in enumerate(_blocks(lmi, a_vertices, b_vertices, sample_time)):
            largest = scaled_eigenvalues(block)[-1]
            block_margin = min(block_margin, -largest)
            if not largest < -MARGIN:
                reasons.append(f"LMI {index} ({lmi['kind']}, {lmi['system']}, vertex {vertex}): "
                               f"not negative definite (scaled largest eigenvalue {largest:.3g})")
        if lmi["kind"] == "ellipsoid":
            c = np.asarray(lmi["C"])
            bound = math.sqrt(lmi["rho"] * np.linalg.eigvalsh(c @ np.linalg.inv(p) @ c.T)[-1])
            if not bound <= lmi["gain"]:                     # NaN (an overflow) fails too
                reasons.append(f"LMI {index}: the stated gain {lmi['gain']:.6g} is below what "
                               f"P implies ({bound:.6g})")
    for figure, (kind, family, key) in _STATED_FIGURES[SYSTEM_FORMAT if system
                                                        else FORMAT].items():
        entries = [lmi[key] for lmi in lmis if lmi["kind"] == kind and lmi["system"] == family]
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
            if document.get("r_max") != design.r_max:
                reasons.append(f"r_max: the certificate states {document.get('r_max')!r} rad/s, "
                               f"its design's envelope is {design.r_max:g} rad/s")
            if [float(r) for r in document["yaw_rates"]] != rebuilt["yaw_rates"]:
                reasons.append(f"yaw_rates: {document['yaw_rates']} are not the vertices of "
                               f"the design's envelope ({rebuilt['yaw_rates']})")
            for kind in ("nominal", "full"):
                stored_a, stored_b = systems[kind]
                same = (len(stored_a) == len(rebuilt[kind]["A"])
                        and all(np.allclose(x, y, rtol=1e-9, atol=1e-12)
                                for x, y in zip(stored_a, rebuilt[kind]["A"]))
                        and np.allclose(stored_b, rebuilt[kind]["B"], rtol=1e-9, atol=1e-15))
                if not same:
                    reasons.append(f"{kind} vertex matrices differ from the design's")
            if document.get("uncertainty") != box_statement(
                    design, document.get("thrust_time_constant")):
                reasons.append(f"uncertainty: the certificate states "
                               f"{document.get('uncertainty')!r}, its design's box is "
                               f"{box_statement(design, document.get('thrust_time_constant'))!r}")
            elif needs_dense_check(design, sample_time) and not reasons:
                found = design_dense_check(document, design,
                                           document.get("thrust_time_constant"), sample_time)
                worst = found["largest_scaled_eigenvalue"]
                if worst >= -MARGIN:
                    where = "inside the box" if design.uncertainty else "between the vertices"
                    reasons.append(f"an inequality fails {where} (worst scaled eigenvalue "
                                   f"{worst:.3g} over {found['yaw_rates']} yaw rates)")
                stated = document.get("dense_check")
                if not isinstance(stated, dict) or set(stated) != set(found) or any(
                        stated[key] != found[key] for key in found
                        if key != "largest_scaled_eigenvalue") or _differs(
                        stated.get("largest_scaled_eigenvalue"), worst):
                    reasons.append(f"dense_check: {stated!r}, re-derived {found!r}")
    margins = {"P": p_margin, "lmi": block_margin}
    if not lmis:
        reasons.append("lmis: the certificate holds no LMI")
    reasons += (_system_claims(document, margins) if system
                else _stated_claims(document, margins))
    if design is not None and document.get("design_digest") == design.digest:
        reasons += _design_claims(document, design)
    return not reasons, reasons, {key: value if math.isfinite(value) else None   # none found,
                                  for key, value in margins.items()}          # or an overflow


def _is_number(value):
    """Whether a JSON value is a number (true and false are not, though Python calls them
    ints)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _differs(stated, derived):
    """Whether a stated number (or nested lists of them) differs from the derived one beyond
    rounding (or is missing)."""
    if stated is None or derived is None:
        return stated is not derived
    if isinstance(stated, bool) is not isinstance(derived, bool):     # true is not 1.0
        return True
    try:
        return not np.allclose(np.asarray(stated, dtype=float), np.asarray(derived, dtype=float),
                               rtol=1e-9, atol=1e-12)
    except (TypeError, ValueError, OverflowError):      # not a number, or none a float holds
        return True


def _stated_claims(document, margins):
    """Reasons the certificate's own statements contradict what it holds."""
    reasons = []
    if document.get("format") != FORMAT:
        reasons.append(f"format: expected {FORMAT!r}, got {document.get('format')!r}")
    if document.get("certified") is not True:
        reasons.append(f"certified: {document.get('certified')!r}; a certificate states true")
    if document.get("status") != "optimal":
        reasons.append(f"status: {document.get('status')!r}; only an optimal solve certifies")
    sampled_envelope = (document.get("sample_time") is not None
                        and _is_number(document.get("r_max")) and document["r_max"] > 0.0)
    if ("dense_check" in document and not sampled_envelope
            and document.get("uncertainty") is None):
        reasons.append("dense_check: only a sampled certificate over an envelope r_max > 0, "
                       "or one over a box, has one")
    lag = document.get("thrust_time_constant")
    if lag is not None and not (_is_number(lag) and math.isfinite(lag)
                                and lag > 0.0):
        reasons.append(f"thrust_time_constant: expected a positive number of seconds or null, "
                       f"got {lag!r}")
    if document.get("with_actuators") is not (lag is not None):
        reasons.append(f"with_actuators: {document.get('with_actuators')!r}, but the thrust "
                       f"lag is {lag!r}")
    for index, lmi in enumerate(document["lmis"]):
        if "C" in lmi:
            n = np.asarray(lmi["P"], dtype=float).shape[0]
            if _differs(lmi["C"], np.hstack([np.eye(6), np.zeros((6, n - 6))])):
                reasons.append(f"LMI {index} ({lmi['kind']}): C is not the output x~ = "
                               "(eta~_v, nu~) its gain is stated for")
    full = document["systems"]["full"]
    decay = [lmi["P"] for lmi in document["lmis"]
             if lmi["kind"] == "decay" and lmi["system"] == "full"]
    at_a_glance = {"A_vertices": full["A_vertices"], "B": full["B_vertices"][0],
                   "P": decay[0] if decay else None}
    reasons += [f"{key}: is not the full loop's entry it repeats" for key, value in
                at_a_glance.items() if key in document and _differs(document[key], value)]
    reasons += _margin_claims(document, margins)
    if "comparison" in document:
        analytic, stated = document["analytic"], document["comparison"]
        try:
            derived = {"decay_rate_ratio": document["decay_rate_nominal"] / analytic["lambda"],
                       "iss_gain_ratio": analytic["gamma"] / document["iss_gain"]}
        except ZeroDivisionError:
            return reasons + ["comparison: not defined for a zero lambda or iss_gain"]
        reasons += [f"comparison: {key} {stated.get(key)!r}, re-derived {value!r}"
                    for key, value in derived.items()
                    if not isinstance(stated, dict) or _differs(stated.get(key), value)]
    return reasons


def _system_claims(document, margins):
    """Reasons a system certificate's own statements contradict what it holds."""
    reasons = [f"{key}: {document.get(key)!r}; a certificate states {value!r}" for key, value in
               (("certified", True), ("status", "optimal")) if document.get(key) != value]
    if set(document["systems"]) != {"user"}:
        reasons.append("systems: a system certificate holds one family, user")
    output = np.asarray(document["C"], dtype=float)
    reasons += [f"LMI {index} ({lmi['kind']}): C is not the certificate's output C"
                for index, lmi in enumerate(document["lmis"])
                if "C" in lmi and _differs(lmi["C"], output)]
    reasons += [f"LMI {index}: stated for {lmi['system']!r}, not the user's system"
                for index, lmi in enumerate(document["lmis"]) if lmi["system"] != "user"]
    return reasons + _margin_claims(document, margins)


def _margin_claims(document, margins):
    """Reasons the stated ``min_eig_margin`` (if any) is not the re-derived one."""
    stated = document.get("min_eig_margin", margins)
    if not isinstance(stated, dict) or any(_differs(stated.get(key), margins[key])
                                           for key in margins):
        return [f"min_eig_margin: {stated!r}, re-derived {margins!r}"]
    return []


def _design_claims(document, design):
    """Reasons the certificate's statements about its design are not the design's."""
    constants = design.law_family.iss_constants(design)
    derived = {"design": design.name, "law": design.law, "rejection": design.rejection}
    reasons = [f"{key}: the certificate states {document.get(key)!r}, its design {value!r}"
               for key, value in derived.items() if document.get(key) != value]
    if _differs(document.get("mu"), design.mu):
        reasons.append(f"mu: the certificate states {document.get('mu')!r}, its design "
                       f"{design.mu!r}")
    analytic = {"k": constants.k, "lambda": constants.lam, "gamma": constants.gamma}
    stated = document.get("analytic")
    reasons += [f"analytic: {key} {stated.get(key) if isinstance(stated, dict) else None!r}, "
                f"the design's {value!r}" for key, value in analytic.items()
                if not isinstance(stated, dict) or _differs(stated.get(key), value)]
    lag = document.get("thrust_time_constant")
    if lag is not None and _differs(lag, design.thrust_time_constant):
        reasons.append(f"thrust_time_constant: the certificate states {lag!r} s, its design's "
                       f"thrust lag is {design.thrust_time_constant!r} s")
    return reasons
