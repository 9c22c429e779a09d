import os

from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests take their example budget from a profile, never from the test itself, so that
# a profile changes how hard they search (HYPOTHESIS_PROFILE=<name> make test):
# - "ci" (default): a fixed, reproducible sequence of examples, modest in number;
# - "explore": many fresh random examples (searching for a new counterexample locally);
# - "nightly": very many fresh random examples (a long scheduled run).
# Tests may set other options (e.g. suppress a health check), never `max_examples`.
_COMMON = {"deadline": None, "print_blob": True,
           "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("ci", derandomize=True, max_examples=40, **_COMMON)
settings.register_profile("explore", derandomize=False, max_examples=1_000, **_COMMON)
settings.register_profile("nightly", derandomize=False, max_examples=10_000, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
