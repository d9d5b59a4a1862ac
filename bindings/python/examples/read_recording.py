#!/usr/bin/env python3
"""A tendon-record session read with Python's `mcap` and its standard JSON
decoding: the `/tendon/sensor` channel written as the CSV that
tendon-replay reads (docs/recordings.md).

    python3 read_recording.py session.mcap session.csv

`repr` keeps every bit of a float, so the CSV replays to the same commands
as the MCAP file.
"""

import csv
import json
import sys

from mcap.reader import make_reader

# The CSV's columns (docs/drivers.md) and the sensor message's fields.
COLUMNS = {"t_s": "plant_time_s", "measured_excitation": "excitation",
           "activation": "activation", "tendon_force_n": "tendon_force_n",
           "mtu_length_m": "mtu_length_m", "mtu_velocity_mps": "mtu_velocity_mps",
           "applied_actuator_force_n": "applied_actuator_force_n"}

with open(sys.argv[1], "rb") as f, open(sys.argv[2], "w", newline="") as out:
    rows = csv.writer(out)
    rows.writerow(COLUMNS)
    for schema, channel, message in make_reader(f).iter_messages(topics=["/tendon/sensor"]):
        sample = json.loads(message.data)
        rows.writerow([repr(sample[field]) for field in COLUMNS.values()])
