"""Writes small.c3d, the fixture of recording's C3D tests, with ezc3d (a
C3D library of its own):

    pip install ezc3d==1.7.2 numpy
    python3 recording/tests/data/small_c3d.py recording/tests/data/small.c3d

Five frames at 1 kHz of one marker HEEL (x = y = 0, z = 10·i mm) and two
analog channels at 2 kHz: EMG_SOL in V (0.001·j) and FORCE in N (1000 + j)."""

import sys

import ezc3d
import numpy as np

c3d = ezc3d.c3d()
c3d["parameters"]["POINT"]["RATE"]["value"] = [1000]
c3d["parameters"]["POINT"]["LABELS"]["value"] = ("HEEL",)
c3d["parameters"]["POINT"]["UNITS"]["value"] = ("mm",)
c3d["parameters"]["ANALOG"]["RATE"]["value"] = [2000]
c3d["parameters"]["ANALOG"]["LABELS"]["value"] = ("EMG_SOL", "FORCE")
c3d["parameters"]["ANALOG"]["UNITS"]["value"] = ("V", "N")
frames = 5
points = np.zeros((4, 1, frames))
points[2, 0, :] = np.arange(frames) * 10.0
points[3, 0, :] = 1.0
c3d["data"]["points"] = points
analogs = np.zeros((1, 2, 2 * frames))
analogs[0, 0, :] = np.arange(2 * frames) * 0.001
analogs[0, 1, :] = 1000.0 + np.arange(2 * frames)
c3d["data"]["analogs"] = analogs
c3d.write(sys.argv[1])
