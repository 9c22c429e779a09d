"""The hypothesis profiles of tests/conftest.py: a profile sets the example budget of every
property test (issue 9 item 9: a profile must not change only the seed)."""

import pathlib
import re

import pytest
from hypothesis import settings

TESTS = pathlib.Path(__file__).parent


@pytest.mark.parametrize("path", sorted(p.name for p in TESTS.glob("test_*.py")))
def test_no_property_test_pins_its_example_budget(path):
    text = (TESTS / path).read_text(encoding="utf-8")
    assert not re.search(r"max_examples\s*=", text)


def test_profiles_search_increasingly_hard():
    budgets = [settings.get_profile(p).max_examples for p in ("ci", "explore", "nightly")]
    assert budgets == sorted(budgets) and budgets[0] < budgets[1] < budgets[2]


def test_ci_profile_is_reproducible_and_the_others_random():
    assert settings.get_profile("ci").derandomize
    assert not settings.get_profile("explore").derandomize
    assert not settings.get_profile("nightly").derandomize
