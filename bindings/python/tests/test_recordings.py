"""A live session recorded by tendon-record, read back by Python's `mcap`
(docs/recordings.md's example), and replayed from the MCAP file and from
the CSV the example made of it: the same commands, bit for bit."""

import csv
import json
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader

from conftest import EXAMPLES, Sandbox, program

SESSION_S = 3
TOPICS = ["/tendon/sensor", "/tendon/command", "/tendon/status", "/tendon/telemetry"]


def record_session(box: Sandbox, out, summary):
    tendond = box.start_tendond()
    recorder = subprocess.Popen(
        [str(program("tendon-record")), "--instance", box.instance, "--out", str(out),
         "--json-summary", str(summary)],
        env=box.env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    box.children.append(recorder)
    assert "recording instance" in recorder.stderr.readline()
    plant = box.run([str(program("plant-sim")), "run", "--instance", box.instance,
                     "--pacing", "realtime", "--duration-s", str(SESSION_S),
                     "--wait-controller-s", "30"], timeout_s=120)
    assert plant.returncode == 0, plant.stderr
    time.sleep(1.5)  # a status after the last command
    box.stop(tendond, signal.SIGINT)
    time.sleep(0.3)
    box.stop(recorder, signal.SIGINT)
    assert recorder.returncode == 0, recorder.stderr.read()
    assert json.loads(summary.read_text())["summary"]["sensor_before_start"] == "0"
    return json.loads(summary.read_text())


def replay(trace, out, columns=(), extra=()):
    box = Sandbox("rreplay")
    try:
        options = [arg for c in columns for arg in ("--column", c)] + list(extra)
        done = box.run([str(program("tendon-replay")), "--trace", str(trace), "--out", str(out)]
                       + options)
        assert done.returncode == 0, done.stderr
    finally:
        box.clean()
    return out.read_bytes()


def test_a_recording_reads_in_python_and_replays_as_its_csv(sandbox, tmp_path):
    session = tmp_path / "session.mcap"
    summary = record_session(sandbox, session, tmp_path / "record.json")["summary"]

    with open(session, "rb") as f:
        reader = make_reader(f)
        counts = reader.get_summary().statistics.channel_message_counts
        channels = reader.get_summary().channels
        by_topic = {channels[i].topic: n for i, n in counts.items()}
        for topic in TOPICS:
            assert by_topic[topic] == int(summary[f"messages {topic}"]), topic
        assert by_topic["/tendon/sensor"] == SESSION_S * 1000
        schemas = {channels[i].topic: reader.get_summary().schemas[channels[i].schema_id]
                   for i in counts}
        sensor_schema = json.loads(schemas["/tendon/sensor"].data)
        assert schemas["/tendon/sensor"].encoding == "jsonschema"
        assert "tendon_force_n" in sensor_schema["properties"]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert metadata["tendon.session"]["instance"] == sandbox.instance
        assert metadata["tendon.recording"]["sensor_gaps"] == "0"

    csv_path = tmp_path / "session.csv"
    done = subprocess.run([sys.executable, str(EXAMPLES / "read_recording.py"), str(session),
                           str(csv_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert len(csv_path.read_text().splitlines()) == SESSION_S * 1000 + 1

    from_mcap = replay(session, tmp_path / "commands-mcap.csv")
    from_csv = replay(csv_path, tmp_path / "commands-csv.csv")
    assert len(from_mcap.splitlines()) == SESSION_S * 100 + 1
    assert from_mcap == from_csv

    # The same session as an OpenSim Storage file with a lab's own labels.
    sto = tmp_path / "session.sto"
    write_storage(csv_path, sto, every=1)
    from_sto = replay(sto, tmp_path / "commands-sto.csv", STO_COLUMNS)
    assert from_sto == from_mcap

    # At 100 Hz, interpolated onto the 1 kHz clock: close to the 1 kHz file
    # (docs/recordings.md gives the bound).
    slow = tmp_path / "session-100hz.sto"
    write_storage(csv_path, slow, every=10)
    from_slow = replay(slow, tmp_path / "commands-100hz.csv", STO_COLUMNS)
    exact, interpolated = forces(from_mcap), forces(from_slow)
    assert len(interpolated) == len(exact)
    errors = [a - b for a, b in zip(interpolated, exact)]
    rms = (sum(e * e for e in errors) / len(errors)) ** 0.5
    assert max(abs(e) for e in errors) <= 25.0 and rms <= 5.0, (max(errors), rms)


def forces(commands: bytes):
    return [float(row["actuator_force_n"]) for row in csv.DictReader(commands.decode().splitlines())]


# The Storage file's labels for the CSV's columns, and the --column options
# that read them.
STO_LABELS = {"t_s": "time", "measured_excitation": "EMG_soleus_env",
              "activation": "soleus_activation", "tendon_force_n": "achilles_force",
              "mtu_length_m": "soleus_mtu_length", "mtu_velocity_mps": "soleus_mtu_speed",
              "applied_actuator_force_n": "exo_force"}
STO_COLUMNS = [f"{field}={label}" for field, label in STO_LABELS.items() if field != "t_s"]


def write_storage(csv_path, sto, every):
    """The CSV's rows (every `every`-th) as an OpenSim Storage file, version 1."""
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))[::every]
    with open(sto, "w") as out:
        out.write(f"session\nversion=1\nnRows={len(rows)}\nnColumns={len(STO_LABELS)}\n"
                  "inDegrees=no\nendheader\n")
        out.write("\t".join(STO_LABELS.values()) + "\n")
        for row in rows:
            out.write("\t".join(row[field] for field in STO_LABELS) + "\n")
