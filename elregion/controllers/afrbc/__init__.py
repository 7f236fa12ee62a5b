"""The adaptive fuzzy-region-based controller (AFRBC) and its parts.

* :mod:`.controller` — :class:`AFRBC`: the law (33), (34), (41)–(43) with explicit state;
* :mod:`.state` — :class:`AFRBCState`, :class:`AFRBCUpdate`, the low-pass of tuned values;
* :mod:`.push` — the joint-space push Δε_q (27) with tuned β/η;
* :mod:`.approximator` — the fuzzy approximator Θ̂ᵀξ and its update law.
"""

from elregion.controllers.afrbc.controller import AFRBC
from elregion.controllers.afrbc.state import AFRBCState, AFRBCUpdate

__all__ = ["AFRBC", "AFRBCState", "AFRBCUpdate"]
