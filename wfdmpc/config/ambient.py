"""Scenario section of the ambient turbulent field (``plant.site.turbulence_model = "ambient"``).

Defaults follow IEC 61400-1 Ed. 3 (2005), Annex B, for a hub height above 60 m (NREL 5-MW: 90 m):
longitudinal turbulence scale parameter Λ₁ = 42 m, Kaimal integral length L_u = 8.1 Λ₁ = 340.2 m,
exponential coherence ``exp(−a·sqrt((f Δy / U)² + (0.12 Δy / L_c)²))`` with a = 12 and
L_c = 8.1 Λ₁ = 340.2 m. The field is synthesised in :mod:`plant.ambient`.
"""

from __future__ import annotations

from wfdmpc.config.base import Section, field


class AmbientConfig(Section):
    integral_length_m: float = field(
        340.2, doc="Kaimal integral length L_u of the longitudinal component (IEC 61400-1 "
        "Ed. 3: 8.1 Λ₁, Λ₁ = 42 m above 60 m hub height)", unit="m", gt=0.0, le=1e5)
    coherence_decrement: float = field(
        12.0, doc="decrement a of the IEC exponential coherence model", gt=0.0, le=100.0)
    coherence_length_m: float = field(
        340.2, doc="coherence scale L_c of the IEC exponential coherence model", unit="m",
        gt=0.0, le=1e5)
    period_s: float = field(
        4096.0, doc="the synthesised field repeats after this much time (FFT synthesis); "
        "longer than spin-up + warm-up + run + the farm's transit time keeps it from repeating",
        unit="s", ge=64.0, le=1e6)
