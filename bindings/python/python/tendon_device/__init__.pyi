"""Type stubs of tendon_device (the native module tendon_device._native)."""

from collections.abc import Iterable, Iterator
from types import TracebackType
from typing import Any, Literal, Optional, TypedDict, Union

from typing_extensions import Unpack

MEASUREMENT_FIELDS: list[str]
REJECT_REASONS: list[str]
PUBLISHER_REFUSAL_REASONS: list[str]

class Measurement(TypedDict):
    """The keyword arguments of DeviceLink.publish and publish_at: every
    field of MEASUREMENT_FIELDS, each required."""

    time_s: float
    tendon_force_n: float
    mtu_length_m: float
    mtu_velocity_mps: float
    activation: float
    excitation: float
    applied_actuator_force_n: float

Status = Literal["waiting_for_controller", "active", "lost"]

class IpcError(OSError):
    """iceoryx2 failed: a service could not be opened, or a sample not sent."""

class LinkConfig:
    """How the device samples and how strict it is with its controller.

    Every argument defaults to the device crate's `LinkConfig::default()`;
    a value out of its range raises ValueError naming it.
    """

    def __init__(
        self,
        *,
        sample_period_ns: int = 1_000_000,
        samples_per_tick: int = 10,
        lost_after_misses: int = 3,
        ramp_ns: int = 50_000_000,
        actuator_min_n: float = 0.0,
        actuator_max_n: float = 1500.0,
        command_max_age_ns: int = 20_000_000,
        command_max_future_ns: int = 1_000_000,
        slew_limit_n_per_s: float = 50_000.0,
    ) -> None: ...
    @property
    def sample_period_ns(self) -> int: ...
    @property
    def samples_per_tick(self) -> int: ...
    @property
    def lost_after_misses(self) -> int: ...
    @property
    def ramp_ns(self) -> int: ...
    @property
    def actuator_min_n(self) -> float: ...
    @property
    def actuator_max_n(self) -> float: ...
    @property
    def command_max_age_ns(self) -> int: ...
    @property
    def command_max_future_ns(self) -> int: ...
    @property
    def slew_limit_n_per_s(self) -> float:
        """How fast the force handed to the actuator may grow [N/s] (inf: no limit)."""
    @property
    def zoh_ns(self) -> int:
        """The hold period, also each tick's deadline after t_k [ns]."""

class Published:
    """What the link stamped on a published sample."""

    @property
    def sequence(self) -> int: ...
    @property
    def tick(self) -> int: ...
    @property
    def is_decision_tick(self) -> bool: ...
    @property
    def tick_mono_ns(self) -> int: ...
    @property
    def publish_mono_ns(self) -> int: ...

class Tick(TypedDict):
    index: int
    seq: int
    intended_ns: int
    plant_late: bool

class FirstCommandEvent(TypedDict):
    kind: Literal["first_command"]
    seq: int
    wall_ns: int

class LostEvent(TypedDict):
    kind: Literal["lost"]
    first_missed: Tick
    force_n: float
    plant_ns: int
    wall_ns: int

class ReachedZeroEvent(TypedDict):
    kind: Literal["reached_zero"]
    plant_ns: int
    wall_ns: int

class RegainedEvent(TypedDict):
    kind: Literal["regained"]
    seq: int
    plant_ns: int
    wall_ns: int

class SlewLimitedEvent(TypedDict):
    kind: Literal["slew_limited"]
    commanded_n: float
    plant_ns: int
    wall_ns: int

Event = Union[FirstCommandEvent, LostEvent, ReachedZeroEvent, RegainedEvent, SlewLimitedEvent]

class Events(Iterator[Event]):
    def __iter__(self) -> "Events": ...
    def __next__(self) -> Event: ...

class DeviceLink:
    """A device's end of the protocol for one tendond instance.

    Use it only on the thread that opened it (RuntimeError elsewhere) and
    not after close() (RuntimeError). Measurement keyword arguments are
    exactly MEASUREMENT_FIELDS, each a finite number in tendond's range;
    anything else raises ValueError naming the field.
    """

    def __init__(self, node_name: str, instance: str, config: Optional[LinkConfig] = None) -> None: ...
    def publish(self, **measurement: Unpack[Measurement]) -> Published:
        """Publishes a measurement stamped now (CLOCK_MONOTONIC)."""
    def publish_at(self, device_ns: int, **measurement: Unpack[Measurement]) -> Published:
        """Publishes the sample at device_ns on the device's own timeline."""
    def force_now(self) -> float:
        """The force to apply now [N]: held command, ramp to zero, or zero."""
    def force_at(self, device_ns: int) -> float:
        """The force to apply at device_ns on the device's own timeline [N]."""
    def wait_command(self, timeout_s: float) -> bool:
        """True once the newest decision tick is answered, False on timeout."""
    def next_event(self) -> Optional[Event]: ...
    def events(self) -> Events:
        """The events not yet collected, oldest first."""
    def counters(self) -> dict[str, Any]:
        """device::LinkCounters by field name; *_by_reason are dicts."""
    def status(self) -> Status:
        """LinkStatus in snake_case; Lost { at_zero } is "lost" (see at_zero)."""
    def at_zero(self) -> bool:
        """Whether the controller is lost and the ramp has reached zero."""
    def controller_present(self) -> bool:
        """Whether tendond publishes commands and subscribes to samples."""
    @property
    def config(self) -> LinkConfig: ...
    @property
    def instance(self) -> str: ...
    @property
    def closed(self) -> bool: ...
    def close(self) -> None:
        """Closes the link; closing twice is allowed."""
    def __enter__(self) -> "DeviceLink": ...
    def __exit__(
        self,
        exc_type: Optional[type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> bool: ...

class EmgEnvelope:
    """Raw surface EMG [mV] to the normalised envelope (DEVICE.md's chain)."""

    def __init__(
        self,
        sample_rate_hz: float,
        high_pass_hz: float = 20.0,
        low_pass_hz: float = 6.0,
        mvc_mv: float = 0.798,
    ) -> None: ...
    def push(self, raw_mv: float) -> float:
        """The envelope in [0, 1] after one raw sample."""
    def filter(self, raw_mv: Iterable[float]) -> Any:
        """The envelope of a recording from the zero state (SciPy's sosfilt):
        a numpy float64 array for a numpy array, else a list of floats."""
    def reset(self) -> None: ...
    @property
    def sample_rate_hz(self) -> float: ...
    @property
    def high_pass_hz(self) -> float: ...
    @property
    def low_pass_hz(self) -> float: ...
    @property
    def mvc_mv(self) -> float: ...
    @property
    def high_pass_sos(self) -> list[list[float]]: ...
    @property
    def low_pass_sos(self) -> list[list[float]]: ...
