"""Certificates of a user's polytopic system, against independent figures, and their re-check."""

import copy
import json
import math

import control
import numpy as np
import pytest

from aff.models.errors import ConfigError
from aff.verify.certificates.polytope import certify_polytope, read_system_file
from aff.verify.certificates.recheck import check_certificate
from aff.verify.cli import main

A1 = np.array([[-1.0, 2.0], [0.0, -3.0]])
A2 = np.array([[-1.5, 1.0], [0.5, -2.0]])
B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])


@pytest.fixture(scope="module")
def certificate():
    return certify_polytope([(A1, B, C), (A2, B, C)], name="two")


def test_its_figures_bound_each_vertex_and_it_rechecks(certificate):
    assert certificate["certified"] and check_certificate(certificate)[0]
    spectral = min(-np.max(np.linalg.eigvals(a).real) for a in (A1, A2))
    assert certificate["decay_rate"] <= spectral
    norms = [control.norm(control.ss(a, B, C, 0.0), p="inf") for a in (A1, A2)]
    assert max(norms) <= certificate["l2_gain"] <= 1.01 * max(norms)


def test_a_single_discrete_vertex_gets_its_spectral_rate_and_hinf_norm():
    h = 0.05
    system = control.c2d(control.ss(A1, B, C, 0.0), h)
    document = certify_polytope([system])
    assert document["certified"] and document["sample_time"] == h
    rate = -math.log(np.max(np.abs(np.linalg.eigvals(system.A)))) / h
    assert 0.99 * rate <= document["decay_rate"] <= rate
    norm = control.norm(system, p="inf")
    assert norm <= document["l2_gain"] <= 1.01 * norm


@pytest.mark.parametrize("forge", [
    lambda d: d.update(l2_gain=0.5 * d["l2_gain"]),
    lambda d: d["lmis"][2].update(gain=0.5 * d["lmis"][2]["gain"]),
    lambda d: d.update(C=[[2.0, 0.0]]),
    lambda d: d["systems"]["user"]["A_vertices"][0][0].__setitem__(0, 0.5),
    lambda d: d.update(analytic={"k": 1.0}),
    lambda d: d.update(status="optimal_inaccurate")])
def test_a_forged_system_certificate_is_invalid(certificate, forge):
    forged = copy.deepcopy(certificate)
    forge(forged)
    assert not check_certificate(forged)[0]


@pytest.mark.parametrize("vertices, message", [
    ([(A1, B, C, np.ones((1, 1)))], "D must be zero"),
    ([(A1, B, C), (A2, B, 2.0 * C)], "C differs"),
    ([(A1, B, C), (np.eye(3), np.ones((3, 1)), np.ones((1, 3)))], "sizes differ"),
    ([(A1, np.ones((3, 1)), C)], "do not fit"),
    ([], "at least one")])
def test_vertices_that_make_no_family_are_refused_naming_why(vertices, message):
    with pytest.raises(ConfigError, match=message):
        certify_polytope(vertices)


def test_certify_system_reads_json_and_npz_and_its_certificate_rechecks(tmp_path, capsys):
    source = tmp_path / "loop.json"
    source.write_text(json.dumps({"A": [A1.tolist(), A2.tolist()], "B": B.tolist(),
                                  "C": C.tolist()}))
    archive = tmp_path / "loop.npz"
    np.savez(archive, A=np.stack([A1, A2]), B=B, C=C)
    out = tmp_path / "certificate.json"
    assert main(["certify-system", str(source), "--out", str(out), "--json"]) == 0
    from_json = json.loads(capsys.readouterr().out)
    assert main(["certify-system", str(archive), "--json"]) == 0
    from_npz = json.loads(capsys.readouterr().out)
    assert from_json["l2_gain"] == pytest.approx(from_npz["l2_gain"], rel=1e-9)
    assert main(["check-certificate", str(out)]) == 0
    assert "VALID" in capsys.readouterr().out
    vertices, dt, name = read_system_file(archive)
    assert len(vertices) == 2 and dt is None and name == "loop"


def test_a_bad_system_file_is_one_line_exit_2(tmp_path, capsys):
    for text, message in (('{"A": [[1]], "C": [[1]]}', "B: missing"),
                          ('{"A": [[1]], "B": [[1]], "C": [[1]], "Q": 1}', "Q: not a field"),
                          ('{"A": "x", "B": [[1]], "C": [[1]]}', "A and B")):
        path = tmp_path / "bad.json"
        path.write_text(text)
        assert main(["certify-system", str(path)]) == 2
        error = capsys.readouterr().err
        assert message in error and len(error.strip().splitlines()) == 1, error
