"""Closed-loop identification: experiment data, excitation, ARX, d2c, indirect plant recovery."""

__all__: list[str] = []
