"""Plants the dispatcher drives: the interfaces, the ideal plant, the registry by name.

Only :mod:`chekhov_run.plants.base` is imported here, so that the dispatcher can use the
interface without importing MuJoCo; the biped lives in :mod:`chekhov_run.plants.biped.plant`,
the plants by name in :mod:`chekhov_run.plants.registry`.
"""

from chekhov_run.plants.base import (
    SUPPORTS,
    ChannelCommand,
    ChannelState,
    EventListener,
    Gains,
    Legged,
    ObservedEvent,
    Plant,
    Push,
    Support,
)

__all__ = [
    "SUPPORTS",
    "ChannelCommand",
    "ChannelState",
    "EventListener",
    "Gains",
    "Legged",
    "ObservedEvent",
    "Plant",
    "Push",
    "Support",
]
