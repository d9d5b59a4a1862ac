"""Writes emg-2khz.csv, the reference of device::emg's test: a raw EMG as
spec DEVICE.md's amplifier makes it (2 kHz, gain 1 mV, floor 0.01 mV, hops
of 0.4 s), and SciPy's envelope of it. Run with SciPy installed:

    python3 emg/tests/data/emg_reference.py > emg/tests/data/emg-2khz.csv
"""
import numpy as np
from scipy import signal

FS_HZ = 2000.0
rng = np.random.default_rng(25)
s = np.arange(int(2.0 * FS_HZ)) / FS_HZ
# A hop's excitation: a half sine over the first 0.15 s of every 0.4 s.
phase = np.mod(s, 0.4)
u = np.where(phase < 0.15, np.sin(np.pi * phase / 0.15), 0.0)
raw = 1.0 * u * rng.standard_normal(s.size) + 0.01 * rng.standard_normal(s.size)
# Six decimals, so that both sides parse the very same doubles.
raw = np.array([float(f"{r:.6f}") for r in raw])

hp = signal.butter(4, 20.0, "highpass", fs=FS_HZ, output="sos")
lp = signal.butter(2, 6.0, "lowpass", fs=FS_HZ, output="sos")
env = np.clip(signal.sosfilt(lp, np.abs(signal.sosfilt(hp, raw))) / 0.798, 0.0, 1.0)
print("raw_mv,envelope")
for r, e in zip(raw, env):
    print(f"{r:.6f},{float(e)!r}")
