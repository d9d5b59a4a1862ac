"""tendon_device: a Python driver's end of tendond's protocol.

`DeviceLink` is the Rust device crate's link (stamps, decision ticks, the
hold, deadlines, the ramp to zero on loss, command validation) and
`EmgEnvelope` its raw-EMG envelope; nothing of either is written again in
Python. See bindings/python/README.md and docs/drivers.md ("Python").
"""

from ._native import (
    MEASUREMENT_FIELDS,
    PUBLISHER_REFUSAL_REASONS,
    REJECT_REASONS,
    DeviceLink,
    EmgEnvelope,
    Events,
    IpcError,
    LinkConfig,
    Published,
)

__all__ = [
    "MEASUREMENT_FIELDS",
    "PUBLISHER_REFUSAL_REASONS",
    "REJECT_REASONS",
    "DeviceLink",
    "EmgEnvelope",
    "Events",
    "IpcError",
    "LinkConfig",
    "Published",
]
