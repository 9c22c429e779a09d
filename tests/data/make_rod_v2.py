"""Regenerates rod_v2.npz: run with main's code at a8e513c (format version 2, before the
impulse records of format version 3), from the repository root:
``python tests/data/make_rod_v2.py``. A rod dropped at 30° on a floor, Newton e = 0.5, three
impacts. Do not rerun with a later version: the file must stay a version-2 file."""

import numpy as np

import hybrid
from systems import rigid_body as rb

if __name__ == "__main__":
    traj = hybrid.simulate(rb.rod(1.0, 1.0, 0.5), [0.0, 0.6, np.pi / 6], [0.3, 0.0, 1.0],
                           (0.0, 0.6), max_impacts=3)
    traj.save("tests/data/rod_v2.npz")
