"""Plants the dispatcher drives: the channel interface, and the MuJoCo biped behind it.

Only :mod:`chekhov_run.plants.base` is imported here, so that the dispatcher can use the
interface without importing MuJoCo; the biped lives in :mod:`chekhov_run.plants.biped.plant`.
"""

from chekhov_run.plants.base import (
    SUPPORTS,
    ChannelCommand,
    ChannelState,
    Gains,
    ObservedEvent,
    Plant,
    Push,
    Support,
)

__all__ = [
    "SUPPORTS",
    "ChannelCommand",
    "ChannelState",
    "Gains",
    "ObservedEvent",
    "Plant",
    "Push",
    "Support",
]
