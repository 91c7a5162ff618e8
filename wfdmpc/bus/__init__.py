"""The Zenoh bus layer: key space, session settings, versioned validated messages, endpoints.

Importing this package does not import zenoh (only :class:`Endpoint` and
:meth:`BusSettings.to_zenoh` do, when used), so a launcher may import it before spawning.
"""

from wfdmpc.bus.codec import BadMessage, Limits, decode, encode
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.schema import (
    AdmmBroadcast,
    AdmmDone,
    AdmmIterate,
    Command,
    Control,
    Kind,
    Measurement,
    Message,
    Reference,
    Setpoint,
    StepData,
    Verification,
)
from wfdmpc.bus.zconfig import BusSettings, free_loopback_port

__all__ = [
    "AdmmBroadcast", "AdmmDone", "AdmmIterate", "BadMessage", "BusSettings", "Command", "Control",
    "FarmKeys", "Kind", "Limits", "Measurement", "Message", "Reference", "Setpoint", "StepData",
    "Verification", "decode", "encode", "free_loopback_port",
]
