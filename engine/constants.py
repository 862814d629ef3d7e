"""Physical constants of the engine, each defined once (the page reads them from the
consist's JSON Schema, ``x-constants``)."""

G = 9.80665
"""Standard gravity [m/s²] (CGPM 1901), used in B_max = μ_a·m·g and the gradient force."""
