"""The disturbance CSV reader: units in the header are honoured or refused, never ignored."""

import numpy as np
import pytest

from aff.models.errors import ConfigError
from aff.models.scalar.disturbances import read_disturbance_csv


def test_a_header_with_units_is_read_in_those_units(tmp_path):
    times, loads = [0.0, 0.5, 2.0], [0.0, 0.25, -0.5]          # min, kN
    plain, scaled = tmp_path / "plain.csv", tmp_path / "scaled.csv"
    plain.write_text("t,d\n" + "".join(f"{60 * t!r},{1e3 * d!r}\n" for t, d in zip(times, loads)))
    scaled.write_text("t [min], d [kN]\n"
                      + "".join(f"{t!r},{d!r}\n" for t, d in zip(times, loads)))
    probe = np.linspace(0.0, 120.0, 13)                  # s
    assert np.allclose(read_disturbance_csv(scaled)(probe), read_disturbance_csv(plain)(probe),
                       rtol=1e-12, atol=0.0)
    assert read_disturbance_csv(scaled)(30.0) == pytest.approx(250.0)       # 0.5 min, 0.25 kN


@pytest.mark.parametrize("header, named", [("t [fortnight],d", "t [fortnight]"),
                                           ("t [s],d [lbf]", "d [lbf]"), ("t [s,d", "t [s")])
def test_a_unit_not_known_is_refused_naming_the_column(tmp_path, header, named):
    csv = tmp_path / "d.csv"
    csv.write_text(f"{header}\n0,0\n10,1\n")
    with pytest.raises(ConfigError, match="line 1, column") as refusal:
        read_disturbance_csv(csv)
    assert repr(named) in str(refusal.value) and "expected" in str(refusal.value)
