"""DeviceLink against a real tendond: counters by LinkCounters' names, the
status strings, the events of a controller that answers and then dies."""

import re
import signal
import time

import pytest
from conftest import REPO, wait_for

import tendon_device

# Where the device crate declares the link's state and its counters.
DEVICE_SOURCES = [REPO / "device" / "src" / f for f in ("core.rs", "counters.rs")]


def device_source() -> str:
    return "\n".join(path.read_text() for path in DEVICE_SOURCES)


def rust_struct_fields(name: str) -> list:
    text = device_source()
    body = re.search(r"pub struct " + name + r" \{(.*?)\n\}", text, re.S).group(1)
    return re.findall(r"^\s*pub (\w+):", body, re.M)


def rust_enum_variants(name: str) -> list:
    text = device_source()
    body = re.search(r"pub enum " + name + r" \{(.*?)\n\}", text, re.S).group(1)
    return re.findall(r"^    ([A-Z]\w*)", body, re.M)


def snake(camel: str) -> str:
    return re.sub(r"(?<!^)([A-Z])", r"_\1", camel).lower()


def measurement(t_s: float) -> dict:
    return dict(
        time_s=t_s,
        tendon_force_n=1030.0,
        mtu_length_m=0.366,
        mtu_velocity_mps=0.0,
        activation=0.05,
        excitation=0.05,
        applied_actuator_force_n=0.0,
    )


def test_counters_have_the_keys_of_link_counters(sandbox):
    with tendon_device.DeviceLink("counters-py", sandbox.instance) as link:
        c = link.counters()
    fields = rust_struct_fields("LinkCounters")
    assert len(fields) > 15
    assert sorted(c) == sorted(fields)
    assert sorted(c["rejected_by_reason"]) == sorted(tendon_device.REJECT_REASONS)
    assert sorted(c["publishers_refused_by_reason"]) == sorted(tendon_device.PUBLISHER_REFUSAL_REASONS)
    assert c["command_force_min_n"] is None and c["samples_published"] == 0


def test_status_strings_are_link_status_variants_in_snake_case():
    assert sorted(snake(v) for v in rust_enum_variants("LinkStatus")) == sorted(
        ["waiting_for_controller", "active", "lost"]
    )


def run_paced(link, seconds: float, start_s: float = 0.0) -> float:
    """A device paced by its own clock: publish every millisecond, ask for
    the force, as a real driver does."""
    t0 = time.monotonic()
    t = 0.0
    while t < seconds:
        link.publish(**measurement(start_s + t))
        link.force_now()
        t = time.monotonic() - t0
        time.sleep(max(0.0, 0.001 - (time.monotonic() - t0 - t)))
    return start_s + t


def test_a_controller_answers_then_dies_active_lost_at_zero(sandbox):
    tendond = sandbox.start_tendond()
    with tendon_device.DeviceLink("status-py", sandbox.instance) as link:
        assert link.status() == "waiting_for_controller"
        wait_for(link.controller_present, 20.0, "tendond")
        t = run_paced(link, 0.2)
        # The first command may take a while on a loaded host; keep going.
        give_up = time.monotonic() + 10.0
        while link.status() != "active" and time.monotonic() < give_up:
            t = run_paced(link, 0.05, t)
        assert link.status() == "active", link.counters()
        t = run_paced(link, 0.3, t)
        events = list(link.events())
        assert events and events[0]["kind"] == "first_command", events
        assert set(events[0]) == {"kind", "seq", "wall_ns"}
        c = link.counters()
        assert c["commands_received"] > 0 and c["ticks_on_time"] > 0
        assert c["command_force_min_n"] is not None

        sandbox.stop(tendond, signal.SIGKILL)
        # Three missed ticks (30 ms), then a 50 ms ramp to zero.
        give_up = time.monotonic() + 5.0
        while not link.at_zero() and time.monotonic() < give_up:
            t = run_paced(link, 0.02, t)
        assert link.status() == "lost" and link.at_zero(), link.counters()
        assert link.force_now() == 0.0
        kinds = [e["kind"] for e in link.events()]
        assert "lost" in kinds and "reached_zero" in kinds, kinds
        assert link.counters()["controller_lost_events"] == 1


def test_events_are_dicts_with_a_kind_and_the_event_fields(sandbox):
    tendond = sandbox.start_tendond()
    with tendon_device.DeviceLink("events-py", sandbox.instance) as link:
        wait_for(link.controller_present, 20.0, "tendond")
        t = 0.0
        give_up = time.monotonic() + 10.0
        while link.status() != "active" and time.monotonic() < give_up:
            t = run_paced(link, 0.05, t)
        sandbox.stop(tendond, signal.SIGKILL)
        give_up = time.monotonic() + 5.0
        while not link.at_zero() and time.monotonic() < give_up:
            t = run_paced(link, 0.02, t)
        events = {}
        while (e := link.next_event()) is not None:
            events[e["kind"]] = e
    lost = events["lost"]
    assert set(lost) == {"kind", "first_missed", "force_n", "plant_ns", "wall_ns"}
    assert set(lost["first_missed"]) == {"index", "seq", "intended_ns", "plant_late"}
    assert isinstance(lost["force_n"], float) and lost["plant_ns"] > 0
    assert set(events["reached_zero"]) == {"kind", "plant_ns", "wall_ns"}
    assert events["reached_zero"]["plant_ns"] >= lost["plant_ns"]
