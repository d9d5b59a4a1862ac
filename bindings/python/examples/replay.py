#!/usr/bin/env python3
"""A Python driver that replays a recorded session through a running tendond
in lockstep, as `tendon-replay` does, and writes what tendond commanded at
every decision tick (one `tick,actuator_force_n` row each).

    python3 replay.py --instance NAME --trace session-1khz.csv --out commands.csv

The recording is CSV at 1 kHz with a header (docs/drivers.md's columns);
row n is the sample at n ms. Every step goes through
`tendon_device.DeviceLink`, the device crate's own link: tendon-replay and
this script give the same commands, bit for bit.
"""

import argparse
import csv
import math
import os
import sys
import time

import tendon_device

SAMPLE_PERIOD_NS = 1_000_000
SAMPLE_PERIOD_S = 0.001
# A tick's command normally comes within milliseconds; tendon-replay gives
# up after the same time.
WAIT_COMMAND_S = 0.5
WAIT_CONTROLLER_S = 20.0


def read_recording(path):
    """The recording's rows as measurements (dicts of the link's fields),
    each number parsed by float() as strtod would."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [name.strip() for name in next(reader)]
        column = {name: i for i, name in enumerate(header)}

        def find(*names, required=True):
            for name in names:
                if name in column:
                    return column[name]
            if required:
                sys.exit(f"{path}: line 1: no column `{names[0]}` in the header")
            return None

        excitation = find("measured_excitation", "excitation")
        activation = find("activation", required=False)
        fields = {
            "tendon_force_n": find("tendon_force_n"),
            "mtu_length_m": find("mtu_length_m"),
            "mtu_velocity_mps": find("mtu_velocity_mps"),
            "applied_actuator_force_n": find("applied_actuator_force_n", "actuator_force_n"),
        }
        rows = []
        for line, row in enumerate(reader, start=2):
            if len(row) != len(header):
                sys.exit(f"{path}: line {line}: {len(row)} fields, the header has {len(header)}")
            m = {name: float(row[i]) for name, i in fields.items()}
            m["excitation"] = float(row[excitation])
            m["activation"] = float(row[activation]) if activation is not None else m["excitation"]
            rows.append(m)
        return rows


def wait_for_controller(link):
    """Waits until a controller listens on the link's instance: a replay
    must not lose its first samples."""
    give_up = time.monotonic() + WAIT_CONTROLLER_S
    while not link.controller_present():
        if time.monotonic() > give_up:
            program = os.path.basename(sys.argv[0])
            sys.exit(f"{program}: no tendond on instance `{link.instance}`")
        time.sleep(0.02)


def summary(link):
    """What the link counted, in one line for the end of a run."""
    c = link.counters()
    return (
        f"{c['samples_published']} samples, {c['decision_ticks']} decision ticks, "
        f"{c['ticks_on_time']} on time, {c['misses']} misses"
    )


def replay(link, rows, out):
    """Publishes every row on the device's own timeline; waits for each
    decision tick's command and writes the force it asks for."""
    out.write("tick,actuator_force_n\n")
    for n, m in enumerate(rows):
        device_ns = n * SAMPLE_PERIOD_NS
        sample = link.publish_at(device_ns, time_s=n * SAMPLE_PERIOD_S, **m)
        if sample.is_decision_tick:
            if link.wait_command(WAIT_COMMAND_S):
                out.write(f"{sample.tick},{link.force_at(device_ns)!r}\n")
            else:
                out.write(f"{sample.tick},\n")
        for event in link.events():
            print(f"replay.py: {event['kind']} at sample {n}", file=sys.stderr)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--instance", required=True, help="the running tendond's instance")
    parser.add_argument("--trace", required=True, help="the 1 kHz recording (CSV)")
    parser.add_argument("--out", required=True, help="where the tick,actuator_force_n rows go")
    args = parser.parse_args()

    rows = read_recording(args.trace)
    # A replay drives no actuator: without the slew limit, force_at gives
    # tendond's command as it came, which tendon-replay writes too.
    config = tendon_device.LinkConfig(slew_limit_n_per_s=math.inf)
    with tendon_device.DeviceLink("replay-py", args.instance, config) as link:
        wait_for_controller(link)
        with open(args.out, "w") as out:
            replay(link, rows, out)
        print(f"replay.py: {summary(link)}", file=sys.stderr)


if __name__ == "__main__":
    main()
