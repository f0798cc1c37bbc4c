"""Certificates of a polytopic LTI family the user brings: the workbench's LMIs on any loop.

A researcher's own loop, x' = A_i x + B_i w, y = C x (or x_{k+1} = A_i x_k +
B_i w_k with a sample time), given by its vertices i, gets the decay rate,
the invariant-ellipsoid (ISS) gain and the L2 gain from w to y of
``aff.verify.certificates.lmi``, with one common Lyapunov function each, so
they hold for every (A, B) in the vertices' convex hull (continuous time:
the LMIs are affine in (A, B); discrete time: their delta-form term is
convex in it). The document is re-checked by
``aff.verify.certificates.recheck.check_certificate`` as a design's is
(format ``aff-system-certificate/1``, fields ``SYSTEM_FIELDS``).
"""

import math
from pathlib import Path

import numpy as np

from aff.models.errors import CertificationError, ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.verify.certificates.lmi import decay_rate, l2_gain, ultimate_bound_gain
from aff.verify.certificates.recheck import SYSTEM_FORMAT, check_certificate


def _as_lists(matrix):
    return np.asarray(matrix, dtype=float).tolist()


def vertex_matrices(vertices):
    """(A_i, B_i, C) of a polytope's vertices, checked, and their sample time (None: continuous).

    Parameters
    ----------
    vertices : sequence
        ``control.StateSpace`` systems, or (A, B, C) or (A, B, C, D) tuples of
        array_likes: the same state, input and output sizes, one C, D zero.

    Raises
    ------
    ConfigError
        Naming the vertex and the reason.
    """
    vertices = list(vertices)
    if not vertices:
        raise ConfigError("vertices: expected at least one system")
    matrices, steps = [], set()
    for index, vertex in enumerate(vertices):
        if hasattr(vertex, "A"):                               # a control.StateSpace
            parts = [vertex.A, vertex.B, vertex.C, vertex.D]
            steps.add(None if vertex.isctime() else float(vertex.dt))
        else:
            parts = list(vertex) + [None] * (4 - len(vertex))
            if not 3 <= len(vertex) <= 4:
                raise ConfigError(f"vertex {index}: expected (A, B, C) or (A, B, C, D)")
        a, b, c = (np.atleast_2d(np.asarray(m, dtype=float)) for m in parts[:3])
        d = np.zeros((c.shape[0], b.shape[1])) if parts[3] is None else np.atleast_2d(
            np.asarray(parts[3], dtype=float))
        n = a.shape[0]
        if a.shape != (n, n) or b.shape[0] != n or c.shape[1] != n or d.shape != (c.shape[0],
                                                                                b.shape[1]):
            raise ConfigError(f"vertex {index}: A {a.shape}, B {b.shape}, C {c.shape} and "
                              f"D {d.shape} do not fit together")
        if not all(np.isfinite(m).all() for m in (a, b, c, d)):
            raise ConfigError(f"vertex {index}: a matrix holds a value that is not finite")
        if np.any(d != 0.0):
            raise ConfigError(f"vertex {index}: D must be zero (the LMIs bound a strictly "
                              "proper loop)")
        matrices.append((a, b, c))
    first = matrices[0]
    for index, (a, b, c) in enumerate(matrices[1:], start=1):
        if a.shape != first[0].shape or b.shape != first[1].shape:
            raise ConfigError(f"vertex {index}: its sizes differ from vertex 0's")
        if not np.array_equal(c, first[2]):
            raise ConfigError(f"vertex {index}: C differs from vertex 0's; the gains are "
                              "stated for one output")
    if len(steps) > 1:
        raise ConfigError("vertices: continuous and discrete systems, or different dt, mixed")
    return [m[0] for m in matrices], [m[1] for m in matrices], first[2], (
        steps.pop() if steps else None)


def certify_polytope(vertices, sample_time=None, name="system"):
    """Certify a user's polytopic LTI family; return the certificate document.

    Parameters
    ----------
    vertices : sequence
        As :func:`vertex_matrices` takes them.
    sample_time : float, optional
        h [s] of discrete-time vertices given as tuples (a discrete
        ``control.StateSpace`` carries its own ``dt``).
    name : str
        What the certificate calls the system.

    Returns
    -------
    dict
        ``certified`` True with ``decay_rate`` [1/s], ``iss_gain`` and
        ``l2_gain`` (from w to y) and the LMIs that state them, re-checked
        (``min_eig_margin``); or ``certified`` False with ``reason``.

    Raises
    ------
    ConfigError
        For vertices that do not make a family (:func:`vertex_matrices`), or
        a sample time that is not a positive number or differs from theirs.
    """
    a_vertices, b_vertices, c, dt = vertex_matrices(vertices)
    if sample_time is not None:
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            raise ConfigError(f"sample_time: expected a positive number of seconds, got "
                              f"{sample_time!r}")
        if dt is not None and not math.isclose(dt, sample_time):
            raise ConfigError(f"sample_time: {sample_time:g} s, but the systems' dt is {dt:g} s")
    h = sample_time if sample_time is not None else dt
    document = {"format": SYSTEM_FORMAT, "name": str(name), "sample_time": h, "C": _as_lists(c),
                "systems": {"user": {"A_vertices": [_as_lists(a) for a in a_vertices],
                                     "B_vertices": [_as_lists(b) for b in b_vertices]}},
                "certified": False}
    try:
        rate, p, solver, status = decay_rate(a_vertices, sample_time=h)
        ellipsoid = ultimate_bound_gain(a_vertices, b_vertices, c, rate, sample_time=h)
        l2 = l2_gain(a_vertices, b_vertices, c, sample_time=h)
    except CertificationError as refusal:
        document.update(reason=str(refusal), status="not certified")
        return document
    document["lmis"] = [
        {"kind": "decay", "system": "user", "rate": rate, "P": _as_lists(p)},
        {"kind": "ellipsoid", "system": "user", "alpha": ellipsoid["alpha"],
         "rho": ellipsoid["rho"], "gain": ellipsoid["gain"], "P": _as_lists(ellipsoid["P"]),
         "C": _as_lists(c)},
        {"kind": "l2", "system": "user", "gain": l2["gain"], "P": _as_lists(l2["P"]),
         "C": _as_lists(c)}]
    document.update(decay_rate=rate, iss_gain=ellipsoid["gain"], l2_gain=l2["gain"],
                    solver="+".join(sorted({solver, ellipsoid["solver"], l2["solver"]})),
                    status="optimal", certified=True)
    valid, reasons, margins = check_certificate(document)
    document["min_eig_margin"] = margins
    document["certified"] = valid
    if not valid:
        document["reason"] = "the independent re-check failed: " + "; ".join(reasons)
    return document


SYSTEM_FILE_FORMAT = FileFormat("system", (
    "A polytopic LTI family of one's own: `aff certify-system FILE.json` or `FILE.npz` "
    "(`verify/certificates/polytope.py`); the certificate holds on the vertices' convex "
    "hull."), (
    Table("", "The fields (an object in JSON, arrays in .npz).", (
        Key("A", "matrix or list of matrices", "-", REQUIRED, "n x n each",
            "the vertices A_i (continuous time, or discrete with dt)"),
        Key("B", "matrix or list of matrices", "-", REQUIRED, "n x m, one, or one per vertex",
            "the input matrix"),
        Key("C", "matrix", "-", REQUIRED, "p x n", "the output every gain is stated for"),
        Key("dt", "number", "s", "continuous time", "> 0", "the sample time of discrete "
            "vertices"),
        Key("name", "string", "-", "the file's stem", "any", "what the certificate calls it"))),
))
"""The system file, field by field (``aff.models.file_format``)."""


def read_system_file(path):
    """(vertices, sample time or None, name) of a system file for ``aff certify-system``.

    JSON: ``{"A": [A_1, A_2, ...], "B": B or [B_1, ...], "C": C, "dt": h}``
    (``dt`` for discrete-time vertices, optional ``name``); ``.npz``: arrays
    ``A`` (k, n, n) or (n, n), ``B`` (n, m) or (k, n, m), ``C`` (p, n) and
    optionally ``dt``.

    Raises
    ------
    ConfigError
        Naming the file and the field.
    """
    from aff.verify.result_files import read_json

    path = Path(path)
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as arrays:
                document = {key: arrays[key].tolist() for key in arrays.files}
        except (OSError, ValueError) as error:
            raise ConfigError(f"{path}: not a readable .npz archive ({error})") from None
    elif path.suffix.lower() == ".json":
        document = read_json(path)
    else:
        raise ConfigError(f"{path}: expected a .json or .npz file")
    if not isinstance(document, dict):
        raise ConfigError(f"{path}: expected an object with A, B and C")
    fields = SYSTEM_FILE_FORMAT.allowed("")
    missing = [key for key in SYSTEM_FILE_FORMAT.required("") if key not in document]
    if missing:
        raise ConfigError(f"{path}: {', '.join(missing)}: missing")
    unknown = sorted(set(document) - set(fields))
    if unknown:
        raise ConfigError(f"{path}: {', '.join(unknown)}: not a field ({', '.join(fields)})")
    try:
        a = np.asarray(document["A"], dtype=float)
        b = np.asarray(document["B"], dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{path}: A and B: expected matrices of numbers") from None
    a_list = [a] if a.ndim == 2 else list(a) if a.ndim == 3 else None
    if a_list is None:
        raise ConfigError(f"{path}: A: expected a matrix or a list of matrices")
    b_list = ([b] * len(a_list) if b.ndim == 2 else list(b) if b.ndim == 3 else None)
    if b_list is None or len(b_list) != len(a_list):
        raise ConfigError(f"{path}: B: expected one matrix, or one per vertex of A")
    dt = document.get("dt")
    if dt is not None and not (isinstance(dt, (int, float)) and not isinstance(dt, bool)):
        raise ConfigError(f"{path}: dt: expected a number of seconds, got {dt!r}")
    try:
        c = np.asarray(document["C"], dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{path}: C: expected a matrix of numbers") from None
    name = str(document.get("name", path.stem))
    return [(a_i, b_i, c) for a_i, b_i in zip(a_list, b_list)], (
        None if dt is None else float(dt)), name
