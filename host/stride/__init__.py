"""Stride host tools: model compiler, console, mock servos, simulation, analysis."""

__version__ = "0.1.0"
