"""The shared TOML table checks of ``aff.models.config``."""

import pytest

from aff.models.config import check_keys
from aff.models.errors import ConfigError


def test_an_unknown_key_is_named_with_each_allowed_key_once():
    allowed = ("kind", "start", "value", "kind", "duration", "kind")     # as kinds concatenate
    with pytest.raises(ConfigError) as refusal:
        check_keys({"kind": "step", "colour": 1}, allowed, "[load]")
    assert str(refusal.value) == ("[load]: unknown key 'colour'; allowed: kind, start, value, "
                                  "duration")


def test_a_missing_required_key_is_named():
    with pytest.raises(ConfigError, match=r"^\[load\]: missing key 'start'$"):
        check_keys({"kind": "step"}, ("kind", "start"), "[load]", required=("start",))
