"""RK45 sweeps up and down in frequency against the harmonic-balance curve:
the jumps at the folds and the hysteresis between them.

    python python/examples/sweep.py [out.png]

Works for any model: replace the pair by e.g. `spurgear.Idler(...)` and plot
the columns of `u_max` (one per element).
"""

import sys

import spurgear

pair = spurgear.SpurPair()
curve = spurgear.frc(pair, 0.4, 1.6)
sw = spurgear.sweep(pair, 0.4, 1.6, 61)
differ = (abs(sw.up.x_max - sw.down.x_max[::-1]) > 1e-3).sum()
print(f"up and down end on different responses at {differ} of {len(sw.up)} frequencies")
print(f"not settled (no periodic orbit within the period limit): {(~sw.up.settled).sum()} up, "
      f"{(~sw.down.settled).sum()} down; period multiples seen: {sorted({int(o) for o in [*sw.up.order, *sw.down.order]})}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("matplotlib is not installed: computed the sweeps only")

fig, ax = plt.subplots(figsize=(8, 4.5))
ax.plot(curve.omega, curve.x_max, "k-", lw=0.8, label="IHBM x_max (all branches)")
ax.plot(sw.up.omega, sw.up.x_max, "^", color="tab:blue", ms=4, label="RK45 sweep up")
ax.plot(sw.down.omega, sw.down.x_max, "v", color="tab:red", ms=4, label="RK45 sweep down")
ax.set_xlabel("Omega")
ax.set_ylabel("x_max")
ax.legend()
out = sys.argv[1] if len(sys.argv) > 1 else "sweep.png"
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"wrote {out}")
