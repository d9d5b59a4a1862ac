"""EmgEnvelope against SciPy's chain (DEVICE.md, "The envelope") on a raw
EMG as DEVICE.md's amplifier makes it, and its refusals."""

import array
import math

import numpy as np
import pytest
from scipy import signal

import tendon_device

FS_HZ = 2000.0
MVC_MV = 0.798


def raw_emg(seconds=3.0, gain_mv=1.0, floor_mv=0.01, seed=2025):
    """raw_j = gain · u(s_j) · n_j + floor · n'_j at 2 kHz (DEVICE.md, "Raw
    EMG"), u a hop's half-sine excitation every 0.4 s, n and n' standard
    normal draws of their own seeded streams."""
    s = np.arange(int(seconds * FS_HZ)) / FS_HZ
    phase = np.mod(s, 0.4)
    u = np.where(phase < 0.15, np.sin(np.pi * phase / 0.15), 0.0)
    n = np.random.default_rng(seed).standard_normal(s.size)
    n_floor = np.random.default_rng(seed + 1).standard_normal(s.size)
    return gain_mv * u * n + floor_mv * n_floor


def scipy_envelope(raw, fs_hz=FS_HZ, high_pass_hz=20.0, low_pass_hz=6.0, mvc_mv=MVC_MV):
    hp = signal.butter(4, high_pass_hz, "highpass", fs=fs_hz, output="sos")
    lp = signal.butter(2, low_pass_hz, "lowpass", fs=fs_hz, output="sos")
    return np.clip(signal.sosfilt(lp, np.abs(signal.sosfilt(hp, raw))) / mvc_mv, 0.0, 1.0)


def test_filter_matches_scipy_to_1e_9_on_a_raw_emg():
    raw = raw_emg()
    ours = tendon_device.EmgEnvelope(FS_HZ).filter(raw)
    reference = scipy_envelope(raw)
    assert isinstance(ours, np.ndarray) and ours.dtype == np.float64 and ours.shape == raw.shape
    assert np.max(np.abs(ours - reference)) <= 1e-9
    # The signal is an envelope worth the name: a full hop reads near 1,
    # the floor between hops near 0.
    assert ours.max() > 0.8 and ours[int(0.37 * FS_HZ)] < 0.2


@pytest.mark.parametrize("fs_hz,high_pass_hz,low_pass_hz,mvc_mv", [(1000.0, 20.0, 6.0, 0.5), (4000.0, 30.0, 10.0, 1.2)])
def test_other_settings_match_scipy_too(fs_hz, high_pass_hz, low_pass_hz, mvc_mv):
    raw = raw_emg(seconds=2.0)
    env = tendon_device.EmgEnvelope(fs_hz, high_pass_hz=high_pass_hz, low_pass_hz=low_pass_hz, mvc_mv=mvc_mv)
    reference = scipy_envelope(raw, fs_hz, high_pass_hz, low_pass_hz, mvc_mv)
    assert np.max(np.abs(env.filter(raw) - reference)) <= 1e-9
    sos_hp = signal.butter(4, high_pass_hz, "highpass", fs=fs_hz, output="sos")
    sos_lp = signal.butter(2, low_pass_hz, "lowpass", fs=fs_hz, output="sos")
    assert np.max(np.abs(np.array(env.high_pass_sos) - sos_hp)) <= 1e-12
    assert np.max(np.abs(np.array(env.low_pass_sos) - sos_lp)) <= 1e-12


def test_push_sample_by_sample_equals_filter_and_filter_leaves_push_state_alone():
    raw = raw_emg(seconds=1.0)
    env = tendon_device.EmgEnvelope(FS_HZ)
    first = [env.push(float(x)) for x in raw[:1000]]
    offline = env.filter(raw)  # from the zero state, not from push's
    rest = [env.push(float(x)) for x in raw[1000:]]
    assert first + rest == list(offline)
    env.reset()
    assert env.push(float(raw[0])) == offline[0]


def test_any_sequence_is_taken_and_a_list_comes_back():
    raw = raw_emg(seconds=0.5)
    env = tendon_device.EmgEnvelope(FS_HZ)
    expected = list(env.filter(raw))
    assert env.filter(raw.tolist()) == expected
    assert env.filter(tuple(raw.tolist())) == expected
    assert env.filter(array.array("d", raw)) == expected
    assert env.filter(x for x in raw.tolist()) == expected
    # Not float64: read element by element.
    assert env.filter(raw.astype(np.float32)).dtype == np.float64
    # Strided, not contiguous.
    strided = np.repeat(raw, 2)[::2]
    assert list(env.filter(strided)) == expected
    assert env.filter([]) == []


def test_defaults_are_device_md_chain():
    env = tendon_device.EmgEnvelope(FS_HZ)
    assert (env.sample_rate_hz, env.high_pass_hz, env.low_pass_hz, env.mvc_mv) == (FS_HZ, 20.0, 6.0, 0.798)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 2e6])
def test_a_raw_sample_that_is_no_emg_raises_and_keeps_the_state(bad):
    env = tendon_device.EmgEnvelope(FS_HZ)
    reference = tendon_device.EmgEnvelope(FS_HZ)
    for x in (0.1, -0.3, 0.2):
        env.push(x)
        reference.push(x)
    with pytest.raises(ValueError, match="raw_mv"):
        env.push(bad)
    assert env.push(0.05) == reference.push(0.05)
    with pytest.raises(ValueError, match=r"raw_mv\[1\]"):
        env.filter([0.0, bad, 0.0])


def test_a_raw_sample_that_is_no_number_raises_value_error():
    env = tendon_device.EmgEnvelope(FS_HZ)
    with pytest.raises(ValueError, match="raw_mv"):
        env.push("0.1")
    with pytest.raises(ValueError, match=r"raw_mv\[2\]"):
        env.filter([0.0, 0.1, "x"])
    with pytest.raises(ValueError, match="one-dimensional"):
        env.filter(np.zeros((3, 2)))


@pytest.mark.parametrize(
    "kwargs,field",
    [
        (dict(sample_rate_hz=0.0), "sample_rate_hz"),
        (dict(sample_rate_hz=math.nan), "sample_rate_hz"),
        (dict(sample_rate_hz=-2000.0), "sample_rate_hz"),
        (dict(sample_rate_hz=2000.0, high_pass_hz=1000.0), "high_pass_hz"),
        (dict(sample_rate_hz=2000.0, high_pass_hz=0.0), "high_pass_hz"),
        (dict(sample_rate_hz=2000.0, low_pass_hz=math.inf), "low_pass_hz"),
        (dict(sample_rate_hz=2000.0, low_pass_hz=-6.0), "low_pass_hz"),
        (dict(sample_rate_hz=2000.0, mvc_mv=0.0), "mvc_mv"),
        (dict(sample_rate_hz=2000.0, mvc_mv=math.nan), "mvc_mv"),
    ],
)
def test_bad_settings_raise_value_error_naming_them(kwargs, field):
    with pytest.raises(ValueError, match=field):
        tendon_device.EmgEnvelope(**kwargs)
