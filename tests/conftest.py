import os

from hypothesis import settings

os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests explore a fixed sequence of examples: a CI run is reproducible and a failure
# can be replayed; set HYPOTHESIS_PROFILE=explore locally to search with fresh random seeds.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
