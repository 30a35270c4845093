"""A design map over (Omega, mu): the worst impact regime among the coexisting
stable responses, one frequency-response curve per damping value.

    python python/examples/design_map.py [out.png]

`spurgear.map` computes the cells of the CLI's map study (`spurgear run
configs/design_map_mu.toml` writes the same cells, and draws the fold and
grazing boundary curves too), with the rows in parallel.
"""

import sys

import numpy as np

import spurgear

REGIMES = {"none": -1, "no_impact": 0, "single_sided": 1, "double_sided": 2}
m = spurgear.map(spurgear.SpurPair(), "mu", 0.05, 0.4, 15, 0.3, 1.8, 151)
worst = np.vectorize(REGIMES.__getitem__)(m.worst)
for i, mu in enumerate(m.p):
    both = int(np.sum(m.stable_count[i] > 1))
    print(f"mu = {mu:.3f}: coexisting stable responses in {both} of {len(m.omega)} columns")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("matplotlib is not installed: computed the map only")

fig, ax = plt.subplots(figsize=(8, 4.5))
cmap = matplotlib.colors.ListedColormap(["lightgrey", "tab:green", "tab:orange", "tab:red"])
mesh = ax.pcolormesh(m.omega, m.p, worst, shading="nearest", cmap=cmap, vmin=-1.5, vmax=2.5)
bar = fig.colorbar(mesh, ax=ax, ticks=[-1, 0, 1, 2])
bar.ax.set_yticklabels(["no stable response", "no impact", "single-sided", "double-sided"])
folds = [b for b in m.boundary if b.kind == "fold"]
ax.plot([b.omega for b in folds], [b.p for b in folds], "k.", ms=3, label="folds (jumps)")
ax.legend(loc="upper right")
ax.set_xlabel("Omega")
ax.set_ylabel("mu")
ax.set_title("Worst impact regime among coexisting stable responses")
out = sys.argv[1] if len(sys.argv) > 1 else "design_map.png"
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"wrote {out}")
