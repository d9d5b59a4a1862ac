"""A simulated session with raw EMG, written as a C3D file by ezc3d (a C3D
library of its own) and read by the project's recording reader:
- replayed through `--emg-column`, the device's envelope chain on the
  float32 raw EMG, within 5 N RMS of the CSV whose excitation the chain made
  in double precision;
- calibrated from the C3D and an OpenSim Storage file together, as well as
  from the CSV.
docs/recordings.md gives the worked example."""

import csv
import json
import math

import ezc3d
import numpy as np

from conftest import Sandbox, program
from test_recordings import forces, replay

HOPS = 8
MVC_MV = 0.798  # DEVICE.md's default, plant-sim's too
SUBJECT_MASS_KG = 38.0  # not the reference subject's 35 kg


def simulate(tmp_path, *options):
    trace, raw = tmp_path / "session.csv", tmp_path / "raw-emg.csv"
    box = Sandbox("c3dsim")
    try:
        done = box.run([str(program("plant-sim")), "simulate", "--amplitude", "0.9",
                        "--period", "0.5", "--hops", str(HOPS), "--emg-source", "raw",
                        "--trace", str(trace), "--trace-every", "4",
                        "--raw-emg-trace", str(raw), "--json", *options])
        assert done.returncode == 0, done.stderr
    finally:
        box.clean()
    return columns(trace), columns(raw), trace


def columns(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}


def write_c3d(path, session, raw, channels):
    """Markers at 1 kHz (the MTU's length as a marker's height, in mm) and
    analog channels at 2 kHz: the raw EMG in V, and `channels` (label: (the
    session's column, unit, units per the column's unit)) interpolated
    between the 1 kHz samples."""
    frames = len(session["t_s"])
    assert len(raw["t_s"]) >= 2 * frames - 1
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [1000]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = ("MTU",)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ("mm",)
    points = np.zeros((4, 1, frames))
    points[2, 0, :] = session["mtu_length_m"] * 1000.0
    points[3, 0, :] = 1.0  # a residual ≥ 0: the cameras saw it
    c3d["data"]["points"] = points
    analog_t = np.arange(2 * frames) / 2000.0
    labels, units = ["EMG_SOL"], ["V"]
    values = [np.append(raw["raw_emg_mv"][: 2 * frames - 1], 0.0)[: 2 * frames] / 1000.0]
    for label, (column, unit, scale) in channels.items():
        labels.append(label)
        units.append(unit)
        values.append(np.interp(analog_t, session["t_s"], session[column]) * scale)
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [2000]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(labels)
    c3d["parameters"]["ANALOG"]["UNITS"]["value"] = tuple(units)
    c3d["data"]["analogs"] = np.array(values)[np.newaxis, :, :]
    c3d.write(str(path))


def test_a_c3d_session_with_raw_emg_replays_within_5_n_rms_of_its_csv(tmp_path):
    session, raw, trace = simulate(tmp_path, "--controller", "nmpc")
    c3d = tmp_path / "session.c3d"
    # The exoskeleton's force in kN: the reader converts a channel's unit
    # to the field's.
    write_c3d(c3d, session, raw, {
        "ACHILLES_F": ("tendon_force_n", "N", 1.0),
        "MTU_V": ("mtu_velocity_mps", "m/s", 1.0),
        "EXO_F": ("actuator_force_n", "kN", 1e-3),
    })

    from_csv = forces(replay(trace, tmp_path / "commands-csv.csv"))
    from_c3d = forces(replay(c3d, tmp_path / "commands-c3d.csv", [
        "tendon_force_n=ACHILLES_F", "mtu_length_m=MTU_z", "mtu_velocity_mps=MTU_V",
        "applied_actuator_force_n=EXO_F"], ["--emg-column", "EMG_SOL", "--mvc-mv", str(MVC_MV)]))
    assert len(from_c3d) == len(from_csv)
    errors = [a - b for a, b in zip(from_c3d, from_csv)]
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    print(f"C3D replay: {len(errors)} commands, RMS {rms:.3f} N, worst {max(map(abs, errors)):.3f} N")
    assert rms <= 5.0, (rms, max(errors, key=abs))
    assert max(from_csv) > 100.0  # the controller assisted: the bound is no trivial one


def calibrate(traces, options=()):
    box = Sandbox("c3dcal")
    try:
        args = [str(program("tendon-study")), "calibrate", "--json"]
        for t in traces:
            args += ["--trace", str(t)]
        done = box.run(args + list(options))
        assert done.returncode == 0, done.stderr
    finally:
        box.clean()
    return json.loads(done.stdout)


def write_storage(path, session, labels):
    """A MuscleAnalysis-like OpenSim Storage file at 1 kHz: `labels` maps
    each of its columns to the session's."""
    with open(path, "w") as out:
        out.write(f"MuscleAnalysis\nversion=1\nnRows={len(session['t_s'])}\n"
                  f"nColumns={len(labels) + 1}\ninDegrees=no\nendheader\n")
        out.write("\t".join(["time", *labels]) + "\n")
        for i in range(len(session["t_s"])):
            cells = [f"{session['t_s'][i]:.6f}"] + [repr(session[c][i]) for c in labels.values()]
            out.write("\t".join(cells) + "\n")


def test_calibrate_recovers_a_subject_from_a_c3d_and_a_storage_file_as_from_its_csv(tmp_path):
    session, raw, trace = simulate(tmp_path, "--controller", "pd", "--mass", str(SUBJECT_MASS_KG))
    c3d, sto = tmp_path / "trial.c3d", tmp_path / "trial.sto"
    # The excitation the fit takes for u, as a lab exports a processed EMG
    # channel; the raw EMG beside it.
    write_c3d(c3d, session, raw, {"SOL_EXC": ("excitation", "", 1.0)})
    write_storage(sto, session, {"soleus_r_length": "mtu_length_m",
                                 "soleus_r_speed": "mtu_velocity_mps",
                                 "soleus_r_tendon_force": "tendon_force_n",
                                 "exo_force": "actuator_force_n"})
    from_csv = calibrate([trace])
    from_files = calibrate([c3d, sto], [
        "--column", "excitation=SOL_EXC", "--column", "mtu_length_m=soleus_r_length",
        "--column", "mtu_velocity_mps=soleus_r_speed",
        "--column", "tendon_force_n=soleus_r_tendon_force",
        "--column", "applied_actuator_force_n=exo_force"])
    assert from_files["muscle_fit"]["converged"] is True
    # The subject is the reference but for the mass, so the fit's start
    # values are the truth of the rest.
    truth = {name: from_csv[name]["start"] for name in
             ("max_isometric_force_n", "tendon_slack_length_m", "tendon_normalized_stiffness")}
    truth["mass_kg"] = SUBJECT_MASS_KG
    for name, value in truth.items():
        csv_error = abs(from_csv[name]["estimate"] / value - 1.0)
        files_error = abs(from_files[name]["estimate"] / value - 1.0)
        print(f"{name}: C3D+sto {from_files[name]['estimate']:.6g}, CSV {from_csv[name]['estimate']:.6g}, truth {value:.6g}")
        assert files_error <= max(2.0 * csv_error, 0.005), (name, files_error, csv_error)
        assert abs(from_files[name]["estimate"] / from_csv[name]["estimate"] - 1.0) < 1e-3, name
