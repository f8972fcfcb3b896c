"""Read a run log into numpy and plot contact force and aperture over time (the paper's
Figure 5 kind), plus force against compression.

    python examples/log_to_numpy.py [run.mcap]       # default: grasp a raspberry first
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import deligrasp

tmp = tempfile.TemporaryDirectory()
path = sys.argv[1] if len(sys.argv) > 1 else deligrasp.grasp("raspberry", log_dir=tmp.name).log_path
log = deligrasp.read_log(path)
s = log.samples
t, force, aperture = s["t"], s["contact_force_n"], s["aperture_mm"]
touching = force > 0.05
print(f"{path}: {len(t)} samples over {t[-1]:.2f} s, outcome {log.outcome['report']['outcome']}")
print(f"peak contact force {force.max():.3f} N, closest aperture {aperture.min():.2f} mm")
if touching.sum() >= 2:
    compression_m = (aperture[touching][0] - aperture[touching]) / 1000.0
    k = np.polyfit(compression_m, force[touching], 1)[0]
    print(f"stiffness from the log: {k:.0f} N/m (least squares over {touching.sum()} samples)")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed (pip install 'deligrasp[plot]'): no plot")
else:
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.plot(t, force, label="contact force (N)")
    a.plot(t, s["force_limit_n"], "--", label="force limit (N)")
    a.set_xlabel("time (s)")
    a2 = a.twinx()
    a2.plot(t, aperture, "k:", label="aperture (mm)")
    a2.set_ylabel("aperture (mm)")
    a.legend(loc="upper left")
    b.plot(aperture[0] - aperture, force, ".")
    b.set_xlabel("closure (mm)")
    b.set_ylabel("contact force (N)")
    out = Path(tmp.name) / "run.png"
    fig.savefig(out)
    print(f"plot {out}")
