"""hopfcochlea: the feed-forward Hopf (Stuart-Landau) cochlea of Ouchi & Nakao (arXiv:1812.08587).

    dz_j/dt = w_j [ (mu_j + i) z_j - |z_j|^2 z_j + F_j ],   F_1 = F_ext,  F_j = kappa z_{j-1}     (Eq. 1)
"""

from .errors import HopfCochleaError, NotConvergedError, SelfOscillationError
from .exact import single_tone_response
from .model import Cochlea
from .steady import steady_state
from .stimulus import Tones, TwoTone
from .units import amplitude_to_db_spl, db_spl_to_amplitude, hz_to_rad_s, rad_s_to_hz

__version__ = "0.1.0"

__all__ = [
    "Cochlea",
    "TwoTone",
    "Tones",
    "steady_state",
    "single_tone_response",
    "HopfCochleaError",
    "NotConvergedError",
    "SelfOscillationError",
    "db_spl_to_amplitude",
    "amplitude_to_db_spl",
    "hz_to_rad_s",
    "rad_s_to_hz",
]
