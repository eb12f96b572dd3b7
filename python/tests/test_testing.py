"""The suite's own rules: what counts as CI (where a missing prerequisite fails instead of skipping)."""
import pytest

import conftest


@pytest.mark.parametrize("value,ci", [("true", True), ("1", True), ("yes", True), ("woodpecker", True),
                                      ("TRUE", True), ("false", False), ("False", False), ("0", False),
                                      ("", False), (None, False)])
def test_ci_is_any_non_empty_value_but_false_or_zero(monkeypatch, value, ci):
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    assert conftest.in_ci() is ci


def test_skip_or_fail_fails_under_ci(monkeypatch):
    monkeypatch.setenv("CI", "1")
    with pytest.raises(pytest.fail.Exception):
        conftest.skip_or_fail("needs something")
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception):
        conftest.skip_or_fail("needs something")
