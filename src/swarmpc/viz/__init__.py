"""Figures and animation, drawn from a run folder (never from live simulation objects)."""
