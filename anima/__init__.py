"""Anima: train physically simulated characters from a declarative spec and steer them live."""

__version__ = "0.1.0"
