"""The spur pair from Python equals `spurgear solve/frc/simulate --json` to the last bit."""

import numpy as np

import spurgear


def test_solve_equals_cli(cli):
    want = cli("solve", "--omega", "1.0")
    r = spurgear.solve(spurgear.SpurPair(), 1.0)
    n = r.harmonics
    assert n == want["harmonics"] == 11
    assert r.coeffs[0] == want["a0"]
    assert r.coeffs[1 : n + 1].tolist() == want["a"]
    assert r.coeffs[n + 1 :].tolist() == want["b"]
    assert (r.x_max, r.x_min, r.regime) == (want["x_max"], want["x_min"], want["regime"])
    assert r.extra["mean"] == want["mean"]
    assert r.extra["half_peak_to_peak"] == want["half_peak_to_peak"]
    assert r.extra["harmonic_amplitudes"].tolist() == want["harmonic_amplitudes"]
    assert r.stable == want["stable"]
    assert [[m.real, m.imag] for m in r.multipliers] == want["floquet_multipliers"]
    assert (r.iterations, r.residual) == (want["iterations"], want["residual"])


def test_solve_with_flags_equals_cli(cli):
    want = cli("solve", "--omega", "0.85", "--mu", "0.1", "--harmonics", "24")
    r = spurgear.solve(spurgear.SpurPair(mu=0.1), 0.85, harmonics=24)
    assert r.coeffs.tolist() == [want["a0"], *want["a"], *want["b"]]
    assert (r.x_max, r.x_min) == (want["x_max"], want["x_min"])


def test_frc_equals_cli(cli):
    want = cli("frc", "--from", "0.2", "--to", "2.0")
    c = spurgear.frc(spurgear.SpurPair(), 0.2, 2.0)
    pts = want["points"]
    assert len(c) == len(pts) > 100
    for name in ("omega", "x_max", "x_min", "a0", "stable"):
        assert getattr(c, name).tolist() == [p[name] for p in pts], name
    assert c.regime.tolist() == [p["regime"] for p in pts]
    mult = [[[m.real, m.imag] for m in row] for row in c.multipliers]
    assert mult == [p["floquet_multipliers"] for p in pts]
    got = [(e.kind, e.detail, e.omega, e.x_max, e.x_min) for e in c.events]
    assert got == [(e["kind"], e["detail"], e["omega"], e["x_max"], e["x_min"]) for e in want["events"]]
    assert c.stop == want["stop"]
    assert len(c.folds()) == 4


def test_steady_state_and_simulate_equal_cli(cli):
    want = cli("simulate", "--omega", "1.0")
    st = spurgear.steady_state(spurgear.SpurPair(), 1.0)
    assert (st.order, st.periods_integrated) == (want["order"], want["periods_integrated"])
    assert (st.x_max, st.x_min, st.regime) == (want["x_max"], want["x_min"], want["regime"])
    assert st.strobe.tolist() == want["strobe"]
    # simulate runs period by period as the steady-state search: the same stroboscopic samples
    sim = spurgear.simulate(spurgear.SpurPair(), 1.0, periods=st.periods_integrated, samples_per_period=8)
    assert np.array_equal(sim.strobe[-1], st.y)
