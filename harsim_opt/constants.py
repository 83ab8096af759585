"""Physical and model constants, each with its source.

SI units throughout: m, kg, N, N·m, Pa, rad.
"""

from __future__ import annotations

#: Gravitational acceleration, m/s², acting along the world -z axis (design convention):
#: standard gravity (9.80665) rounded as the paper's loads are (98.1 N for 10 kg).
GRAVITY = 9.81

#: Poisson's ratio of the spine material, as the seed paper (Guerra et al., HARSIM,
#: section 4, after Goel 1988, Shirazi-Adl 1984, Lavaste 1992).
POISSON_SPINE = 0.46

#: Relaxation of the effective Young's modulus (seed paper, section 4, Figure 1):
#: start value, Pa, and the deformation limits at any node, m and rad.
E_START = 1.0e9
RELAX_MAX_DISPLACEMENT = 0.0005
RELAX_MAX_ROTATION = 0.0085

#: Dynamic factor for rapid movements: static results times about 1.2
#: (McGill SM, Norman RW, J Biomech 1985;18(12):877-885, as cited by the seed paper, sec. 7).
DYNAMIC_FACTOR = 1.2

#: NIOSH back compression design limit, N (Waters et al. 1993): the default of a study's
#: ``max_compression`` constraint.
NIOSH_COMPRESSION_DESIGN = 3400.0

#: A design whose peak IDP is within this fraction of a person's best counts as near-best
#: in study reports: differences this small are below what the model resolves (its
#: validation errors are tenths of a MPa).
NEAR_BEST = 0.02
