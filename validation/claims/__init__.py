"""The paper's claims, each checked by an experiment with a verdict (``nnbs claims``).

:func:`run_claims` runs every row on one Problem and returns a :class:`ClaimsResult`
(``to_dict()``, ``summary()``, ``.plot(out_dir)``); the sizes are in :mod:`nnbs.claims.settings`,
the rows in :mod:`nnbs.claims.experiments` (finite time, Theorem 4, learning) and
:mod:`nnbs.claims.tracking` (dead-zone knowledge, settling, sample rate), the variants in
:mod:`nnbs.claims.variants`, the verdict rules in :mod:`nnbs.claims.verdicts`, the decay
classifier in :mod:`nnbs.claims.decay`, the Theorem 4 bound in :mod:`nnbs.claims.uub`.
"""
from .decay import DECAY_KINDS, DecayFit, fit_decay, time_to_band
from .result import ClaimsResult
from .settings import FULL, QUICK, Claim, ClaimsSettings
from .study import CLAIM_IDS, run_claims
from .uub import lyapunov_algebra
from .verdicts import VERDICTS

__all__ = ["CLAIM_IDS", "VERDICTS", "DECAY_KINDS", "DecayFit", "fit_decay", "time_to_band", "Claim",
           "ClaimsSettings", "FULL", "QUICK", "ClaimsResult", "run_claims", "lyapunov_algebra"]
