"""What the logged channels are called in the figures: words first, the paper's symbol beside.

A controller declares each channel with a unit and a short description
(:class:`~elregion.controllers.base.Channel`), which for the paper's quantities is mostly the
symbol and its equation number ("A1 = Δε_q + JᵀΔε_x of (34)"). A figure is read by someone who
does not have the paper open, so :data:`CHANNEL_NAMES` gives the built-in controllers' channels
a name in words and a short symbol; a channel it does not know (a new controller's) is named by
its declared description, its symbol being the channel's name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from elregion.viz.plots.view import unit_text

if TYPE_CHECKING:
    from elregion.controllers.base import Channel

__all__ = ["CHANNEL_NAMES", "ChannelName", "channel_name"]


@dataclass(frozen=True)
class ChannelName:
    """A channel's name in a figure.

    Attributes:
        words: What it is, in words ("velocity error").
        symbol: The paper's symbol ("z₂"), or ``""`` where the paper has none.
        definition: What the symbol stands for ("q̇ − α₁"), shown after it in the title.
        unit: Its unit as the axis shows it (``–`` for a dimensionless one).
        short: Name on the y axis and in the legend when there is no symbol ("kept share").
    """

    words: str
    symbol: str
    definition: str = ""
    unit: str = "–"
    short: str = ""

    @property
    def title(self) -> str:
        """``velocity error z₂ = q̇ − α₁ [rad/s]``: the panel's title."""
        symbol = f" {self.symbol}" if self.symbol else ""
        definition = f" = {self.definition}" if self.definition and self.symbol else ""
        return f"{self.words}{symbol}{definition} [{self.unit}]"

    @property
    def label(self) -> str:
        """``z₂``: the name on the y axis and in the legend."""
        return self.symbol or self.short or self.words

    @property
    def axis_label(self) -> str:
        """``z₂ [rad/s]``: the y-axis label."""
        return f"{self.label} [{self.unit}]"


#: (words, symbol, definition, short name) of the built-in controllers' channels, by channel
#: name; the unit is the channel's own.
CHANNEL_NAMES: dict[str, tuple[str, str, str, str]] = {
    # AFRBC and region (elregion.controllers.afrbc), the paper's Sec. IV
    "push_norm": ("size of the region push", "‖Δε_q‖", "", ""),
    "potential": ("singular-region potentials", "P_s + P_x", "", ""),
    "z2": ("velocity error", "z₂", "q̇ − α₁", ""),
    "A1": ("region push plus task pull", "A₁", "Δε_q + JᵀΔε_x", ""),
    "alpha1": ("virtual velocity the joints follow", "α₁", "", ""),
    "s": ("task pull along the desired velocity", "s", "Δε_xᵀẋ_d", ""),
    "budget_scale": ("share of the task pull kept within the torque budget (1: all)", "", "",
                     "kept share"),
    "torque_guard": ("factor on the corrective torque that kept the command within the "
                     "limits (1: untouched)", "", "", "guard factor"),
    "boundary_layer": ("boundary layer of the switching term Λ sat(z₂/φ) (inf: no switching "
                       "term)", "φ", "", ""),
    "pull_stiffness_scale": ("share of the task pull kept to hold its joint-space stiffness "
                             "within the velocity loop's (1: untouched)", "", "",
                             "stiffness share"),
    # dls and pinv
    "sigma_min": ("smallest singular value of J", "σ_min", "", ""),
    "damping": ("damping of the inverse", "λ", "", ""),
    # servo
    "condition_number": ("condition number of J", "κ", "", ""),
    "servo_scale": ("slow-down of the command near a singularity", "s(κ)", "", ""),
}


def channel_name(name: str, info: Channel | None) -> ChannelName:
    """How the channel ``name`` (declared as ``info``, if known) is called in a figure.

    Args:
        name: The channel's name (a key of ``SimulationResult.channels``).
        info: Its declaration (unit, description), or None when the run does not carry it.

    Returns:
        Its words and symbol from :data:`CHANNEL_NAMES`, else its declared description and its
        name; its declared unit (``?`` when undeclared).
    """
    unit = unit_text(info.unit) if info is not None else "?"
    if name in CHANNEL_NAMES:
        words, symbol, definition, short = CHANNEL_NAMES[name]
        return ChannelName(words, symbol, definition, unit, short)
    words = info.doc if info is not None and info.doc else name
    return ChannelName(words, "", "", unit, name)
