"""The same cover and D-fit in every process (issue 13).

The bundled thesis case's link-2 design differed from one run of ``ilc run`` to the next: the
D-fit's least-squares solver (MINPACK's lmder through scipy's ``leastsq``) took different steps
from identical residuals and Jacobians depending on the state of the process's memory, and the
cover's order choice and the D-K iteration turned that into another controller. Each child
process here first allocates, fills and frees arrays of odd sizes (a different pattern in each
child and between repetitions), then computes the cover; every result must be bit-identical.
"""

import subprocess
import sys
from pathlib import Path

DATA = Path(__file__).with_name("data") / "link2_cover_target.npz"

# |G_i/Gn - 1| of the link-2 uncertainty set on the 300 frequencies the cover's fit sees
# (w-plane images at dt = 0.004 s, raised to the thesis's W2 (5.10)): a plant 1 + e over a
# nominal 1 has exactly that envelope (up to rounding), so the public ucover fits this curve.
_CHILD = r"""
import hashlib, sys
import numpy as np
from robust import ucover

data = np.load(sys.argv[1])
rng = np.random.default_rng(int(sys.argv[2]))
kept = []
for repetition in range(2):
    clutter = [rng.standard_normal(int(n)) * 1e3 for n in rng.integers(1, 5000, 300)]
    kept.extend(clutter[::7])
    del clutter
    cover = ucover(1.0 + data["target"], np.ones(data["omega"].size), 3, omega=data["omega"])
    digest = hashlib.sha256()
    for a in (cover.system.A, cover.system.B, cover.system.C, cover.system.D, cover.weight,
              np.array([t for _, t in cover.tried])):
        digest.update(np.ascontiguousarray(a, dtype=float).tobytes())
    print(cover.order, digest.hexdigest())
"""


def test_the_cover_is_bit_identical_in_fresh_processes_whatever_was_allocated_before():
    children = [subprocess.Popen([sys.executable, "-c", _CHILD, str(DATA), str(seed)], stdout=subprocess.PIPE,
                                 text=True) for seed in (1, 2)]
    outputs = []
    for child in children:
        stdout, _ = child.communicate(timeout=120)
        assert child.returncode == 0
        outputs.extend(stdout.split("\n")[:-1])
    assert len(outputs) == 4
    assert len(set(outputs)) == 1, outputs
