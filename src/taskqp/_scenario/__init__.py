"""The modules behind :mod:`taskqp.scenario` (import from there)."""
