#!/usr/bin/env python3
"""An Open-Source Leg style ankle-exoskeleton driver: opensourceleg's
SoftRealtimeLoop at 1 kHz, the measurements published through
tendon_device.DeviceLink, tendond's force written through an opensourceleg
actuator class, the raw EMG turned into the excitation by EmgEnvelope.

    python3 osl_loop.py --instance NAME --trace session-1khz.csv --out commands.csv
    python3 osl_loop.py --instance NAME --live --duration-s 60

--trace (lockstep, the default): the recording's rows, sample n on the
device's own timeline at n ms, each decision tick waiting for its command;
its `tick,actuator_force_n` rows equal tendon-replay's bit for bit.
--live: the lab's hardware (LabSensors, AnkleExoActuator below: override
the methods marked LAB), each sample stamped on CLOCK_MONOTONIC and the
force asked for every millisecond.
"""

import argparse
import math
import os
import sys

import tendon_device
from opensourceleg.actuators.base import (
    CONTROL_MODE_CONFIGS,
    CONTROL_MODES,
    MOTOR_CONSTANTS,
    ActuatorBase,
)
from opensourceleg.utilities import SoftRealtimeLoop

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from replay import read_recording, summary, wait_for_controller  # noqa: E402  (the same driver)

SAMPLE_PERIOD_NS = 1_000_000
SAMPLE_PERIOD_S = 0.001
WAIT_COMMAND_S = 0.5


class AnkleExoActuator(ActuatorBase):
    """The lab's ankle actuator: a motor pulling a cable along the Achilles
    line of action. tendond commands a force along that line [N]; the loop
    writes it as the output torque force × moment arm [N·m] through
    `set_output_torque`, the opensourceleg actuator call, in TORQUE mode.

    LAB: subclass this and put your drive's SDK call in `set_output_torque`
    (and `start`/`stop`/`update`), or pass one of opensourceleg's own
    actuators (DephyActuator, MoteusActuator, TMotorMITCANActuator) to
    `run_live`: the loop calls only start, stop, update, set_control_mode
    and set_output_torque. As it is, it keeps the torque it was given.
    """

    def __init__(self, moment_arm_m: float, tag: str = "ankle", **kwargs):
        constants = MOTOR_CONSTANTS(
            MOTOR_COUNT_PER_REV=16384,
            NM_PER_AMP=0.1133,
            MAX_CASE_TEMPERATURE=80.0,
            MAX_WINDING_TEMPERATURE=110.0,
        )
        super().__init__(tag=tag, gear_ratio=1.0, motor_constants=constants, frequency=1000, **kwargs)
        self.moment_arm_m = moment_arm_m
        self.output_torque_nm = 0.0

    def torque_for_force(self, force_n: float) -> float:
        return force_n * self.moment_arm_m

    @property
    def _CONTROL_MODE_CONFIGS(self) -> CONTROL_MODE_CONFIGS:
        return CONTROL_MODE_CONFIGS()

    def start(self) -> None:  # LAB: open the bus, enable the drive
        self._is_open = True

    def stop(self) -> None:  # LAB: zero the torque, disable the drive
        self.output_torque_nm = 0.0
        self._is_open = False

    def update(self) -> None:  # LAB: read the drive's state
        pass

    def set_output_torque(self, value: float) -> None:  # LAB: the drive's torque set-point
        self.output_torque_nm = value

    # Not used by this loop: a drive that needs them implements them.
    def _unused(self, *_args, **_kwargs):
        raise NotImplementedError("not used by osl_loop.py; implement it for your drive")

    set_motor_voltage = set_motor_current = set_motor_position = set_motor_torque = _unused
    set_current_gains = set_position_gains = _set_impedance_gains = home = _unused

    # Not read by this loop: zero until a drive that has them reads them here.
    motor_position = motor_velocity = motor_voltage = motor_current = property(lambda self: 0.0)

    @property
    def motor_torque(self) -> float:
        return self.output_torque_nm

    # LAB: the drive's thermistors [°C]; room temperature until they are read.
    case_temperature = winding_temperature = property(lambda self: 25.0)


class LabSensors:
    """The lab's measurements: a load cell on the tendon (or the cable), the
    musculotendon length and velocity from the joint encoder, the force the
    actuator applies, and the EMG amplifier's raw samples, whose envelope
    is the sample's excitation (and activation, lacking an estimate).

    LAB: subclass and implement `read_bus` and `read_raw_emg_mv`.
    """

    def __init__(self, emg_rate_hz: float = 2000.0, mvc_mv: float = 0.798):
        self.envelope = tendon_device.EmgEnvelope(emg_rate_hz, mvc_mv=mvc_mv)
        self.excitation = 0.0

    def read_bus(self) -> dict:
        """tendon_force_n, mtu_length_m, mtu_velocity_mps and
        applied_actuator_force_n, as read now."""
        raise NotImplementedError("LabSensors.read_bus: read your load cell, encoder and drive")

    def read_raw_emg_mv(self) -> list:
        """The raw EMG samples [mV] that arrived since the last call (two
        per millisecond at 2 kHz)."""
        raise NotImplementedError("LabSensors.read_raw_emg_mv: read your EMG amplifier")

    def measurement(self, time_s: float) -> dict:
        for raw_mv in self.read_raw_emg_mv():
            self.excitation = self.envelope.push(raw_mv)
        return dict(self.read_bus(), time_s=time_s, excitation=self.excitation, activation=self.excitation)


def run_lockstep(link, rows, actuator, out) -> None:
    """One recorded row per loop iteration; a decision tick waits for its
    command, whose force goes to the actuator and to `out`."""
    actuator.set_control_mode(CONTROL_MODES.TORQUE)
    out.write("tick,actuator_force_n\n")
    n = 0

    def step() -> int:
        nonlocal n
        if n == len(rows):
            return 0
        device_ns = n * SAMPLE_PERIOD_NS
        sample = link.publish_at(device_ns, time_s=n * SAMPLE_PERIOD_S, **rows[n])
        answered = sample.is_decision_tick and link.wait_command(WAIT_COMMAND_S)
        force_n = link.force_at(device_ns)
        actuator.set_output_torque(actuator.torque_for_force(force_n))
        actuator.update()
        if sample.is_decision_tick:
            out.write(f"{sample.tick},{force_n!r}\n" if answered else f"{sample.tick},\n")
        for event in link.events():
            print(f"osl_loop.py: {event['kind']} at sample {n}", file=sys.stderr)
        n += 1
        return 1

    SoftRealtimeLoop(dt=SAMPLE_PERIOD_S, report=False).run(step)


def run_live(link, sensors, actuator, duration_s: float) -> None:
    """The device's own 1 kHz loop: measure, publish, write the force the
    link asks for (held command, ramp to zero, or zero)."""
    actuator.set_control_mode(CONTROL_MODES.TORQUE)
    loop = SoftRealtimeLoop(dt=SAMPLE_PERIOD_S, report=False)
    for t_s in loop:
        if t_s >= duration_s:
            loop.stop()
            continue
        link.publish(**sensors.measurement(t_s))
        actuator.set_output_torque(actuator.torque_for_force(link.force_now()))
        actuator.update()
        for event in link.events():
            print(f"osl_loop.py: {event['kind']} at {t_s:.3f} s", file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--instance", required=True, help="the running tendond's instance")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--trace", help="lockstep replay of this 1 kHz recording (CSV)")
    source.add_argument("--live", action="store_true", help="the lab's hardware (LabSensors)")
    parser.add_argument("--out", help="lockstep: where the tick,actuator_force_n rows go")
    parser.add_argument("--duration-s", type=float, default=10.0, help="live: how long to run")
    parser.add_argument(
        "--moment-arm-m", type=float, default=0.05, help="cable force to output torque (Achilles moment arm)"
    )
    args = parser.parse_args()
    if args.trace and not args.out:
        parser.error("--trace needs --out")

    rows = read_recording(args.trace) if args.trace else None
    actuator = AnkleExoActuator(moment_arm_m=args.moment_arm_m)
    # Replaying a recording, the commands are compared with tendon-replay's:
    # without the slew limit force_at gives them as they came. Live, the
    # device's default limit holds.
    config = tendon_device.LinkConfig(slew_limit_n_per_s=math.inf) if rows else None
    with tendon_device.DeviceLink("osl-loop", args.instance, config) as link, actuator:
        wait_for_controller(link)
        if rows is not None:
            with open(args.out, "w") as out:
                run_lockstep(link, rows, actuator, out)
        else:
            run_live(link, LabSensors(), actuator, args.duration_s)
        print(f"osl_loop.py: {summary(link)}, status {link.status()}", file=sys.stderr)


if __name__ == "__main__":
    main()
