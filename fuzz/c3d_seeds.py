"""Seeds of the read_c3d corpus: small C3D files by ezc3d (a C3D library of
its own), markers only, analog channels only, and both:

    pip install ezc3d==1.7.2 numpy==1.26.4
    python3 fuzz/c3d_seeds.py fuzz/corpus/read_c3d   # then rename to seed-*.c3d

With recording/tests/data/small.c3d as seed-small.c3d."""
import sys

import ezc3d
import numpy as np

out = sys.argv[1]
def make(name, markers, channels, frames, spf, integer=False):
    c = ezc3d.c3d()
    c['parameters']['POINT']['RATE']['value'] = [100]
    c['parameters']['ANALOG']['RATE']['value'] = [100 * spf]
    if not markers:
        c['data']['points'] = np.zeros((4, 0, frames))
    if markers:
        c['parameters']['POINT']['LABELS']['value'] = tuple(f'M{i}' for i in range(markers))
        c['parameters']['POINT']['UNITS']['value'] = ('mm',)
        p = np.ones((4, markers, frames)); p[:3] = np.random.default_rng(1).normal(size=(3, markers, frames)) * 100
        c['data']['points'] = p
    if not channels:
        c['data']['analogs'] = np.zeros((1, 0, frames * spf))
    if channels:
        c['parameters']['ANALOG']['LABELS']['value'] = tuple(f'A{i}' for i in range(channels))
        c['parameters']['ANALOG']['UNITS']['value'] = tuple('V' for i in range(channels))
        c['data']['analogs'] = np.random.default_rng(2).normal(size=(1, channels, frames * spf))
    c.write(f'{out}/{name}.c3d')
make('points', 2, 0, 8, 1)
make('analog', 0, 2, 8, 2)
make('both', 1, 3, 6, 4)
