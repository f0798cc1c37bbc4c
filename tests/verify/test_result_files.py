"""Results are written whole or not at all, and a target that cannot be replaced is named."""

import pytest

from aff.models.errors import ConfigError
from aff.verify.result_files import atomic_path, write_json


def test_a_target_that_cannot_be_replaced_is_named_and_nothing_is_left(tmp_path):
    target = tmp_path / "result.json"
    target.mkdir()                                   # rename onto a folder fails
    with pytest.raises(ConfigError, match=r"result\.json: cannot be written"):
        with atomic_path(target) as temporary:
            with open(temporary, "w") as handle:
                handle.write("{}")
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_a_write_protected_file_is_not_replaced(tmp_path):
    target = tmp_path / "result.json"
    target.write_text("old")
    target.chmod(0o444)
    with pytest.raises(ConfigError, match="write-protected; not replaced"):
        write_json(target, {"figure": 1.0})
    assert target.read_text() == "old" and len(list(tmp_path.iterdir())) == 1
