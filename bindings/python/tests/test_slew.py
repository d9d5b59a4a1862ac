"""The device's slew limit from Python: a controller that steps from 0 to
1500 N at once reaches the actuator no faster than the LinkConfig's
slew_limit_n_per_s, and the link counts it and says so in an event.

The controller is tendon-probe answering every tick with 1500 N, under the
name tendond (a copy of it in a folder of the test's), which is what the
link's publisher policy admits from this uid."""

import shutil
import subprocess
import time

import pytest
from conftest import program, wait_for

import tendon_device
from test_link import measurement

STEP_N = 1500.0


def stepping_controller(sandbox, tmp_path):
    fake = tmp_path / "tendond"
    shutil.copy(program("tendon-probe"), fake)
    child = subprocess.Popen(
        [str(fake), "publish-command", "--node-name", "tendond", "--instance", sandbox.instance,
         "--answer", "--force-n", str(STEP_N), "--hold-s", "30"],
        env=sandbox.env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sandbox.children.append(child)
    return child


@pytest.mark.parametrize("rate_n_per_s", [20_000.0, 5_000.0])
def test_a_step_to_1500_n_reaches_the_actuator_no_faster_than_the_slew_limit(
        sandbox, tmp_path, rate_n_per_s):
    config = tendon_device.LinkConfig(slew_limit_n_per_s=rate_n_per_s)
    assert config.slew_limit_n_per_s == rate_n_per_s
    with tendon_device.DeviceLink("slew-py", sandbox.instance, config) as link:
        stepping_controller(sandbox, tmp_path)
        wait_for(link.controller_present, 20.0, "the stepping controller")
        forces, t0 = [], time.monotonic()
        while time.monotonic() - t0 < 10.0 and (not forces or forces[-1][1] < STEP_N):
            link.publish(**measurement(time.monotonic() - t0))
            forces.append((time.monotonic_ns(), link.force_now()))
            time.sleep(0.001)
        assert forces[-1][1] == STEP_N, (forces[-5:], link.counters())
        # Between two asks the force grew at most rate × the time between
        # them (the link judges on its own clock, read inside force_now:
        # allow the 2 ms the two reads may lie apart).
        for (t_a, f_a), (t_b, f_b) in zip(forces, forces[1:]):
            assert f_b - f_a <= rate_n_per_s * ((t_b - t_a) * 1e-9 + 0.002), (f_a, f_b)
        rising = [t for t, f in forces if 0.0 < f < STEP_N]
        assert rising, "the step was limited"
        # From the first force seen on, the rest of the way took at least
        # its share of the rate.
        first_nonzero, first_n = next((t, f) for t, f in forces if f > 0.0)
        reached = next(t for t, f in forces if f == STEP_N)
        assert (reached - first_nonzero) * 1e-9 >= (STEP_N - first_n) / rate_n_per_s - 0.002
        c = link.counters()
        assert c["slew_limit_events"] >= 1 and c["slew_limited_samples"] >= 10, c
        kinds = [e for e in link.events() if e["kind"] == "slew_limited"]
        assert kinds and kinds[0]["commanded_n"] == STEP_N, kinds


def test_a_slew_limit_that_is_no_rate_raises_value_error_naming_it():
    for bad in (0.0, -1.0, float("nan"), "fast"):
        with pytest.raises(ValueError, match="slew_limit_n_per_s"):
            tendon_device.LinkConfig(slew_limit_n_per_s=bad)
    assert tendon_device.LinkConfig(slew_limit_n_per_s=float("inf")).slew_limit_n_per_s == float("inf")
    assert tendon_device.LinkConfig().slew_limit_n_per_s == 50_000.0
