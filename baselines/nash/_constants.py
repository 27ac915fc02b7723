"""Constants of the compiled solver: the sampling grids, the parameter vector's layout and the
ids of the 1-D functions (scaled units ``ā_P = v̄_P = 1``; see :mod:`baselines.nash`).
"""

from __future__ import annotations

import math

import numpy as np

PI = math.pi
TWO_PI = 2.0 * math.pi
INF = math.inf
NAN = math.nan

# Coarse thrust-heading grid that locates the saturated components of Z (uniform, offset so
# that no grid heading is exactly along an axis of a symmetric state).
N_COARSE = 40
# The coarse grid of the full search's second try at a state where the first found no contact.
N_COARSE_RETRY = 1440
# Samples per saturated component (cosine-clustered towards its ends).
N_SAT = 24
# Uniform heading grid of the cheap first tier.
N_UNIFORM = 48
# Extra samples per component for the headings perpendicular to a (nearly) capped velocity, and
# the margin 1 - |v|²/v̄P² under which a pursuer counts as nearly capped.
N_KINK = 14
NEAR_CAP = 1e-2
# Samples (in τ) per interval between consecutive tangency roots, on the circular arc.
N_ARC = 24
# Offset (rad) on both sides of a fold at which the envelope is evaluated.
FOLD_EPS = 1e-9
# Relative slack of the "first contact is the top point itself" certificate.
CERT_TOL = 1e-10

UNI_STEP = TWO_PI / N_UNIFORM
UNI_TH = -PI + UNI_STEP * (np.arange(N_UNIFORM) + 0.5)
UNI_COS = np.cos(UNI_TH)
UNI_SIN = np.sin(UNI_TH)
UNI_PHI = UNI_TH - UNI_TH[0]
KINK_OFFS = np.array([0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0])
U_OPEN = 0.5 * (1.0 - np.cos(np.pi * np.arange(N_SAT) / (N_SAT - 1)))
U_PER = np.arange(N_SAT) / N_SAT
ARC_PHI = np.linspace(0.0, np.pi, N_ARC)
ARC_PHI[0], ARC_PHI[-1] = 2e-6, np.pi - 2e-6
ARC_U = 0.5 * (1.0 - np.cos(ARC_PHI))
# The refinements' "no precomputed samples" argument.
NO_SAMPLES = np.zeros(0)

# Parameter vector of the 1-D functions: the state, then what the function needs.
P_DX, P_DY, P_VX, P_VY, P_E, P_R = 0, 1, 2, 3, 4, 5
P_LO, P_HI, P_PER, P_BR, P_REF, P_UEX, P_UEY, P_KIND = 6, 7, 8, 9, 10, 11, 12, 13
P_LEN = 14
# Function ids.
F_SUPPORT = 0  # θ -> min over τ >= t_θ of the quadratic (t2t)
F_SEQ_TAU = 1  # φ -> τ of a saturated sequence's branch, -inf where invalid
F_SEQ_THE = 2  # φ -> wrap(θE - ref) on a sequence (saturated or arc), NaN where invalid
F_SEQ_MARGIN = 3  # φ -> validity margin on a sequence
F_CROSS = 4  # θ -> (O × W)/|W| of the line (u_E) against the trajectory θ
F_CHI = 5  # θ -> signed miss distance chi of the coasting trajectory θ from the evader line
F_ABS_CHI = 6  # θ -> |chi|
F_R_MARGIN = 7  # θ -> r - |chi|
F_OBJECTIVE = 8  # θ -> capture time of the coasting trajectory θ (dilated; inf where it misses)
KIND_SAT = 0.0
KIND_ARC = 1.0
