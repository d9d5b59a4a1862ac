"""The Python examples as drivers of a real tendond: their rows equal
tendon-replay's on the same recording, bit for bit."""

import csv
import sys

import pytest
from conftest import EXAMPLES, RECORDING, Sandbox, program

WAIT_S = 600.0


def rows(path) -> list:
    """(tick, force or None) per decision tick, parsed as doubles."""
    with open(path, newline="") as f:
        return [
            (int(r["tick"]), float(r["actuator_force_n"]) if r["actuator_force_n"] else None)
            for r in csv.DictReader(f)
        ]


def recording_rows() -> int:
    with open(RECORDING) as f:
        return sum(1 for _ in f) - 1


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """tendon-replay's commands on the recording (it starts its own tendond)."""
    assert RECORDING.is_file(), f"{RECORDING}: the 1 kHz fixture recording is missing"
    box = Sandbox("replay")
    out = tmp_path_factory.mktemp("reference") / "commands.csv"
    try:
        done = box.run([str(program("tendon-replay")), "--trace", str(RECORDING), "--out", str(out)], WAIT_S)
    finally:
        box.clean()
    assert done.returncode == 0, done.stderr
    ticks = rows(out)
    # Worth comparing: nearly every tick answered, and assistance commanded.
    assert len(ticks) == (recording_rows() + 9) // 10
    answered = [f for _, f in ticks if f is not None]
    assert len(answered) >= 0.95 * len(ticks), done.stderr
    assert max(answered) > 0.0
    return ticks


@pytest.mark.parametrize("example", ["replay.py", "osl_loop.py"])
def test_the_example_commands_equal_tendon_replay_s_bit_for_bit(example, reference, sandbox, tmp_path):
    out = tmp_path / "commands.csv"
    log = tmp_path / "tendond.log"
    sandbox.start_tendond(log=log)
    done = sandbox.run(
        [
            sys.executable,
            str(EXAMPLES / example),
            "--instance",
            sandbox.instance,
            "--trace",
            str(RECORDING),
            "--out",
            str(out),
        ],
        WAIT_S,
    )
    assert done.returncode == 0, done.stderr + log.read_text()
    ours = rows(out)
    assert len(ours) == len(reference)
    for mine, theirs in zip(ours, reference):
        assert mine == theirs, (example, mine, theirs)


class SyntheticLab:
    """Stands in for a lab's hardware in osl_loop's live mode: a standing
    person's numbers and a raw EMG of 2 kHz (two samples a millisecond)."""

    @staticmethod
    def sensors(osl_loop):
        import random

        class Sensors(osl_loop.LabSensors):
            def __init__(self):
                super().__init__(emg_rate_hz=2000.0)
                self.rng = random.Random(25)
                self.raw = []

            def read_bus(self):
                return dict(
                    tendon_force_n=1030.0, mtu_length_m=0.366, mtu_velocity_mps=0.0, applied_actuator_force_n=0.0
                )

            def read_raw_emg_mv(self):
                batch = [0.3 * self.rng.gauss(0.0, 1.0) for _ in range(2)]
                self.raw.extend(batch)
                return batch

        return Sensors()


def test_the_osl_loop_live_publishes_every_millisecond_and_writes_the_force(sandbox, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    import osl_loop

    import tendon_device

    sandbox.start_tendond()
    sensors = SyntheticLab.sensors(osl_loop)
    torques = []

    class Actuator(osl_loop.AnkleExoActuator):
        def set_output_torque(self, value):
            torques.append(value)
            super().set_output_torque(value)

    actuator = Actuator(moment_arm_m=0.05)
    with tendon_device.DeviceLink("osl-live-py", sandbox.instance) as link, actuator:
        osl_loop.wait_for_controller(link)
        osl_loop.run_live(link, sensors, actuator, duration_s=1.0)
        c = link.counters()
        assert link.status() == "active", c
        # The loop's own pace: at most one sample per millisecond (fewer
        # when the host stalls the interpreter).
        assert 250 <= c["samples_published"] <= 1002, c
        assert c["ticks_on_time"] > 0, c
        # One actuator write per sample, within the actuator's limits.
        assert len(torques) == c["samples_published"]
        assert all(0.0 <= t <= actuator.torque_for_force(1500.0) for t in torques)
    # The excitation published was the envelope of the raw EMG.
    expected = tendon_device.EmgEnvelope(2000.0).filter(sensors.raw)[-1]
    assert sensors.excitation == expected and 0.0 < expected < 1.0
