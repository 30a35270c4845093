"""A design map over (Omega, mu): the worst impact regime among the coexisting
responses, from one frequency-response curve per damping value.

    python python/examples/design_map.py [out.png]

For a fine map with fold and grazing boundary curves use the CLI's map study
(`spurgear run configs/design_map_mu.toml`); this is the same question from a
notebook, in a few seconds.
"""

import sys

import numpy as np

import spurgear

REGIMES = {"no_impact": 0, "single_sided": 1, "double_sided": 2}
omegas = np.linspace(0.3, 1.8, 151)
mus = np.linspace(0.05, 0.4, 15)
worst = np.zeros((len(mus), len(omegas)))
base = spurgear.SpurPair()
for i, mu in enumerate(mus):
    c = spurgear.frc(base.with_param("mu", float(mu)), 0.25, 1.85)
    reg = np.array([REGIMES[r] for r in c.regime])
    # every branch crossing a column counts (coexisting responses past the folds)
    for j, om in enumerate(omegas):
        crossing = np.nonzero(np.diff(np.sign(c.omega - om)))[0]
        worst[i, j] = max((max(reg[k], reg[k + 1]) for k in crossing), default=0)
    print(f"mu = {mu:.3f}: {len(c)} points, {len(c.folds())} folds")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("matplotlib is not installed: computed the map only")

fig, ax = plt.subplots(figsize=(8, 4.5))
mesh = ax.pcolormesh(omegas, mus, worst, shading="nearest", cmap="viridis", vmin=0, vmax=2)
bar = fig.colorbar(mesh, ax=ax, ticks=[0, 1, 2])
bar.ax.set_yticklabels(["no impact", "single-sided", "double-sided"])
ax.set_xlabel("Omega")
ax.set_ylabel("mu")
ax.set_title("Worst impact regime among coexisting responses")
out = sys.argv[1] if len(sys.argv) > 1 else "design_map.png"
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"wrote {out}")
