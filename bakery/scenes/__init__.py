"""Scenes with known answers: the analytic test scenes (analytic.py), the solid textures
(procedural.py), the built-in demo (demo.py), and `bakery bench`, which measures every knob that
trades speed for accuracy on them (bench.py)."""

from bakery.scenes.analytic import *  # noqa: F401,F403
