"""Concrete systems built on :mod:`hybrid`: each module builds a ``MechanicalSystem``."""
