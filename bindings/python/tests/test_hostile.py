"""Hostile use of DeviceLink and LinkConfig: every bad value is a ValueError
naming its field, a foreign thread or a closed link a RuntimeError, and
nothing aborts the interpreter."""

import math
import signal
import subprocess
import sys
import threading
import time

import pytest

import tendon_device

GOOD = dict(
    time_s=0.0,
    tendon_force_n=1000.0,
    mtu_length_m=0.366,
    mtu_velocity_mps=0.0,
    activation=0.1,
    excitation=0.1,
    applied_actuator_force_n=0.0,
)

# Just outside what tendond accepts (protocol::SampleLimits defaults).
OUT_OF_RANGE = [
    ("time_s", -1e-9),
    ("time_s", 1.1e7),
    ("tendon_force_n", -1.5),
    ("tendon_force_n", 50_001.0),
    ("mtu_length_m", 0.0),
    ("mtu_length_m", 2.0),
    ("mtu_velocity_mps", 50.5),
    ("mtu_velocity_mps", -50.5),
    ("activation", -0.02),
    ("activation", 1.02),
    ("excitation", -0.02),
    ("excitation", 2.01),
    ("applied_actuator_force_n", 20_001.0),
    ("applied_actuator_force_n", -20_001.0),
]


@pytest.fixture
def link(sandbox):
    with tendon_device.DeviceLink("hostile-py", sandbox.instance) as link:
        yield link


def test_the_fields_are_device_measurement_s():
    assert tendon_device.MEASUREMENT_FIELDS == list(GOOD)


def test_a_good_measurement_is_published(link):
    first = link.publish(**GOOD)
    assert (first.sequence, first.tick, first.is_decision_tick) == (1, 0, True)
    second = link.publish_at(1_000_000, **GOOD)
    assert (second.sequence, second.is_decision_tick) == (2, False)
    assert link.counters()["samples_published"] == 2


@pytest.mark.parametrize("field", list(GOOD))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_value_raises_value_error_naming_the_field(link, field, bad):
    for publish in (link.publish, lambda **m: link.publish_at(0, **m)):
        with pytest.raises(ValueError, match=f"`{field}` = .* is not finite"):
            publish(**dict(GOOD, **{field: bad}))
    assert link.counters()["samples_published"] == 0


@pytest.mark.parametrize("field,bad", OUT_OF_RANGE)
def test_a_value_out_of_range_raises_value_error_naming_the_field(link, field, bad):
    with pytest.raises(ValueError, match=f"`{field}` = .* is outside"):
        link.publish(**dict(GOOD, **{field: bad}))
    with pytest.raises(ValueError, match=f"`{field}`"):
        link.publish_at(0, **dict(GOOD, **{field: bad}))
    assert link.counters()["samples_published"] == 0


@pytest.mark.parametrize("field", list(GOOD))
def test_a_missing_field_raises_value_error_naming_it(link, field):
    m = dict(GOOD)
    del m[field]
    with pytest.raises(ValueError, match=f"missing field `{field}`"):
        link.publish(**m)
    with pytest.raises(ValueError, match=f"missing field `{field}`"):
        link.publish_at(0, **m)


def test_no_fields_at_all_names_the_first(link):
    with pytest.raises(ValueError, match="missing field `time_s`"):
        link.publish()


def test_an_unknown_field_raises_value_error_naming_it(link):
    with pytest.raises(ValueError, match="unknown field `tendon_force`"):
        link.publish(**dict(GOOD, tendon_force=1.0))
    with pytest.raises(ValueError, match="unknown field `plant_time_s`"):
        link.publish_at(0, **dict(GOOD, plant_time_s=1.0))


@pytest.mark.parametrize("bad", ["1.0", None, [1.0], object()])
def test_a_value_that_is_no_number_raises_value_error_naming_the_field(link, bad):
    with pytest.raises(ValueError, match="`excitation` must be a number"):
        link.publish(**dict(GOOD, excitation=bad))


def test_ints_and_numpy_floats_are_numbers(link):
    np = pytest.importorskip("numpy")
    link.publish(**dict(GOOD, time_s=0, tendon_force_n=np.float64(900.0), excitation=np.float32(0.25)))


@pytest.mark.parametrize("bad", [-1, 10**16 + 1, 2**64 - 1, 2**64, 1.5, "0", None])
def test_a_bad_device_ns_raises_value_error(link, bad):
    with pytest.raises(ValueError, match="device_ns"):
        link.publish_at(bad, **GOOD)
    with pytest.raises(ValueError, match="device_ns"):
        link.force_at(bad)


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, 1e9])
def test_a_bad_timeout_raises_value_error(link, bad):
    with pytest.raises(ValueError, match="timeout_s"):
        link.wait_command(bad)


def test_wait_command_with_no_tick_open_is_false_at_once(link):
    assert link.wait_command(0.0) is False


def every_call(link):
    """Each of DeviceLink's calls, by name."""
    return {
        "publish": lambda: link.publish(**GOOD),
        "publish_at": lambda: link.publish_at(0, **GOOD),
        "force_now": link.force_now,
        "force_at": lambda: link.force_at(0),
        "wait_command": lambda: link.wait_command(0.01),
        "next_event": link.next_event,
        "events": lambda: list(link.events()),
        "counters": link.counters,
        "status": link.status,
        "at_zero": link.at_zero,
        "controller_present": link.controller_present,
        "close": link.close,
        "__enter__": link.__enter__,
    }


def test_every_call_from_another_thread_raises_runtime_error(link):
    outcomes = {}

    def use():
        for name, call in every_call(link).items():
            try:
                call()
                outcomes[name] = "returned"
            except RuntimeError as e:
                outcomes[name] = str(e)
            except BaseException as e:  # a PanicException would land here
                outcomes[name] = f"{type(e).__name__}: {e}"

    t = threading.Thread(target=use)
    t.start()
    t.join()
    for name, outcome in outcomes.items():
        assert "another thread" in outcome or "other than the one that opened it" in outcome, (name, outcome)
    # Still open and usable on its own thread.
    assert not link.closed
    link.publish(**GOOD)


def test_every_call_after_close_raises_runtime_error(sandbox):
    link = tendon_device.DeviceLink("closed-py", sandbox.instance)
    events = link.events()
    link.close()
    link.close()  # twice is fine
    assert link.closed
    for name, call in every_call(link).items():
        if name == "close":
            continue
        with pytest.raises(RuntimeError, match="closed"):
            call()
    with pytest.raises(RuntimeError, match="closed"):
        next(events)


def test_the_context_manager_closes_the_link_also_on_an_exception(sandbox):
    with pytest.raises(KeyError):
        with tendon_device.DeviceLink("ctx-py", sandbox.instance) as link:
            raise KeyError("driver failed")
    assert link.closed
    # The services are free again for the next device.
    with tendon_device.DeviceLink("ctx-py", sandbox.instance) as again:
        again.publish(**GOOD)


def test_a_second_device_on_one_instance_is_refused_with_ipc_error(link, sandbox):
    with pytest.raises(tendon_device.IpcError, match="publisher"):
        tendon_device.DeviceLink("second-py", sandbox.instance)
    assert issubclass(tendon_device.IpcError, OSError)


@pytest.mark.parametrize(
    "node,instance,field",
    [
        ("ok", "", "instance name"),
        ("ok", "a/b", "instance name"),
        ("ok", "x" * 300, "instance name"),
        ("x" * 300, "ok", "node name"),
        ("a\x00b", "ok", "node name"),
    ],
)
def test_bad_names_raise_value_error(sandbox, node, instance, field):
    with pytest.raises(ValueError, match=field):
        tendon_device.DeviceLink(node, instance)


@pytest.mark.parametrize(
    "field,bad",
    [
        ("sample_period_ns", 0),
        ("sample_period_ns", -1),
        ("sample_period_ns", 10**10),
        ("sample_period_ns", 1e6),
        ("samples_per_tick", 0),
        ("samples_per_tick", 10**4),
        ("lost_after_misses", 0),
        ("lost_after_misses", 2**40),
        ("ramp_ns", -5),
        ("ramp_ns", 10**12),
        ("actuator_min_n", math.nan),
        ("actuator_max_n", math.inf),
        ("actuator_max_n", 1e9),
        ("actuator_max_n", "1500"),
        ("command_max_age_ns", 0),
        ("command_max_future_ns", -1),
    ],
)
def test_bad_link_config_values_raise_value_error_naming_the_field(field, bad):
    with pytest.raises(ValueError, match=f"`{field}`"):
        tendon_device.LinkConfig(**{field: bad})


def test_actuator_limits_must_be_ordered():
    with pytest.raises(ValueError, match="actuator_max_n"):
        tendon_device.LinkConfig(actuator_min_n=100.0, actuator_max_n=100.0)


def test_link_config_defaults_are_the_device_crate_s():
    c = tendon_device.LinkConfig()
    assert (c.sample_period_ns, c.samples_per_tick, c.lost_after_misses, c.ramp_ns) == (
        1_000_000,
        10,
        3,
        50_000_000,
    )
    assert (c.actuator_min_n, c.actuator_max_n) == (0.0, 1500.0)
    assert (c.command_max_age_ns, c.command_max_future_ns, c.zoh_ns) == (20_000_000, 1_000_000, 10_000_000)
    assert c == tendon_device.LinkConfig(ramp_ns=50_000_000)
    with pytest.raises(TypeError):
        tendon_device.LinkConfig(1_000_000)  # keywords only


def test_a_link_opens_with_its_config(sandbox):
    config = tendon_device.LinkConfig(samples_per_tick=5, actuator_max_n=800.0)
    with tendon_device.DeviceLink("cfg-py", sandbox.instance, config) as link:
        assert link.config == config
        ticks = [link.publish_at(n * 1_000_000, **GOOD).is_decision_tick for n in range(10)]
        assert ticks == [True, False, False, False, False] * 2


HOSTILE_PROGRAM = r"""
import gc, sys, threading, tendon_device
link = tendon_device.DeviceLink("drop-py", sys.argv[1])
box = [link]
del link
# The last reference dies on another thread: the link is leaked there,
# never dropped on the wrong thread, and never aborts.
t = threading.Thread(target=lambda: (box.clear(), gc.collect()))
t.start(); t.join()
env = tendon_device.EmgEnvelope(2000.0)
for bad in (float("nan"), 1e300):
    try:
        env.push(bad)
    except ValueError:
        pass
print("survived")
"""


def test_a_link_dropped_on_another_thread_does_not_abort_the_interpreter(sandbox):
    done = subprocess.run(
        [sys.executable, "-c", HOSTILE_PROGRAM, sandbox.instance],
        env=sandbox.env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "survived"


def test_a_call_while_the_owner_waits_for_a_command_is_a_runtime_error(link):
    """wait_command releases the interpreter: another thread runs meanwhile,
    and its calls on the busy link are refused, never a panic."""
    link.publish_at(0, **GOOD)  # a decision tick that no tendond answers
    events = link.events()
    outcomes = []
    started = threading.Event()

    def meddle():
        started.wait()
        time.sleep(0.3)  # well inside the owner's wait
        for call in (link.status, link.force_now, lambda: next(events), lambda: list(link.events())):
            try:
                call()
                outcomes.append("returned")
            except RuntimeError as e:
                outcomes.append(str(e))
            except BaseException as e:
                outcomes.append(f"{type(e).__name__}: {e}")

    t = threading.Thread(target=meddle)
    t.start()
    started.set()
    assert link.wait_command(3.0) is False
    t.join()
    # Ran during the wait (the interpreter was released), refused as busy.
    assert len(outcomes) == 4 and all("borrowed" in o for o in outcomes), outcomes


WAITING_PROGRAM = r"""
import sys, tendon_device
link = tendon_device.DeviceLink("sigint-py", sys.argv[1])
link.publish_at(0, time_s=0.0, tendon_force_n=1000.0, mtu_length_m=0.366, mtu_velocity_mps=0.0,
                activation=0.1, excitation=0.1, applied_actuator_force_n=0.0)
print("waiting", flush=True)
link.wait_command(60.0)
"""


def test_ctrl_c_interrupts_wait_command(sandbox):
    child = subprocess.Popen(
        [sys.executable, "-c", WAITING_PROGRAM, sandbox.instance],
        env=sandbox.env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout.readline().strip() == "waiting"
        time.sleep(0.2)
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=20)
        assert time.monotonic() - sent < 10.0
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert "KeyboardInterrupt" in err, err
    # Python ends on an uncaught KeyboardInterrupt by SIGINT itself: no abort.
    assert child.returncode == -signal.SIGINT, (child.returncode, err)
