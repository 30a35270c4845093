"""The baseline frequency-response curve (IHBM, N = 11) with its stability and events.

    python python/examples/baseline_frc.py [out.png]

Prints the events; draws x_max and x_min over Omega (stable solid, unstable
dotted) with the folds marked, when matplotlib is installed.
"""

import sys

import numpy as np

import spurgear

curve = spurgear.frc(spurgear.SpurPair(), 0.2, 2.0)
print(f"{len(curve)} points, stop {curve.stop}")
for e in curve.events:
    print(f"{e.kind:16s} {e.detail:14s} Omega = {e.omega:.6f}  x_max = {e.x_max:.4f}  x_min = {e.x_min:.4f}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("matplotlib is not installed: printed the events only")

fig, ax = plt.subplots(figsize=(8, 4.5))
for col, label in ((curve.x_max, "x_max"), (curve.x_min, "x_min")):
    stable = np.where(curve.stable, col, np.nan)
    unstable = np.where(~curve.stable, col, np.nan)
    (line,) = ax.plot(curve.omega, stable, label=f"{label} (stable)")
    ax.plot(curve.omega, unstable, ":", color=line.get_color(), label=f"{label} (unstable)")
folds = curve.folds()
ax.plot([e.omega for e in folds], [e.x_max for e in folds], "kv", label="folds")
ax.axhline(1.0, color="grey", lw=0.5)
ax.axhline(-1.0, color="grey", lw=0.5)
ax.set_xlabel("Omega")
ax.set_ylabel("x")
ax.set_title("Baseline spur pair: frequency response (IHBM, N = 11)")
ax.legend(fontsize=8)
out = sys.argv[1] if len(sys.argv) > 1 else "baseline_frc.png"
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"wrote {out}")
