"""Shapes and dtypes of the results, the generic path, configs and run_config."""

import numpy as np
import pytest

import spurgear
from test_errors import IDLER


def test_solution_shapes():
    r = spurgear.solve(spurgear.SpurPair(), 1.0, harmonics=16)
    assert r.coeffs.shape == (33,) and r.coeffs.dtype == np.float64
    assert r.multipliers.shape == (2,) and r.multipliers.dtype == np.complex128
    assert r.u_max.shape == (1,) and r.element_names == ["mesh"]
    t = np.linspace(0.0, r.period, 7)
    x = r.time_series(t)
    assert x.shape == (7,) and x.dtype == np.float64
    assert x[0] == pytest.approx(x[-1], abs=1e-12)
    assert r.x_min - 1e-9 <= x.min() and x.max() <= r.x_max + 1e-9
    assert r.residual < 1e-10 and r.iterations >= 1


def test_curve_shapes():
    c = spurgear.frc(spurgear.SpurPair(), 0.5, 1.5, harmonics=8)
    k = len(c)
    for name in ("lam", "omega", "x_max", "x_min", "a0"):
        col = getattr(c, name)
        assert col.shape == (k,) and col.dtype == np.float64, name
    assert c.stable.dtype == np.bool_ and c.regime.shape == (k,)
    assert c.multipliers.shape == (k, 2) and c.multipliers.dtype == np.complex128
    assert c.coeffs.shape == (k, 17)
    assert c.u_max.shape == (k, 1)
    assert np.all(c.x_max >= c.x_min)
    assert {e.kind for e in c.events} >= {"fold", "grazing"}


def test_monitor_threads_change_nothing_but_rounding():
    # the corrector's side is the same whatever evaluates the multipliers and events
    base = spurgear.frc(spurgear.SpurPair(), 0.5, 1.5, harmonics=8)
    for threads in (0, 2):
        c = spurgear.frc(spurgear.SpurPair(), 0.5, 1.5, harmonics=8, monitor_threads=threads)
        assert np.array_equal(c.omega, base.omega) and np.array_equal(c.coeffs, base.coeffs)
        assert np.max(np.abs(c.multipliers - base.multipliers)) < 1e-12
        assert [e.kind for e in c.events] == [e.kind for e in base.events]
        assert np.allclose([e.omega for e in c.events], [e.omega for e in base.events], rtol=0, atol=1e-12)


def test_a_shorter_max_step_keeps_the_events():
    base = spurgear.frc(spurgear.SpurPair(), 0.85, 1.1)
    short = spurgear.frc(spurgear.SpurPair(), 0.85, 1.1, max_step=0.05)
    assert len(short.omega) > len(base.omega) + 10
    assert base.events and [e.kind for e in short.events] == [e.kind for e in base.events]
    assert np.allclose([e.omega for e in short.events], [e.omega for e in base.events], rtol=0, atol=1e-9)


def test_param_curve_in_mu():
    c = spurgear.param(spurgear.SpurPair(), "mu", 0.85, 0.3, 0.05)
    assert c.parameter == "mu"
    assert c.lam[0] == pytest.approx(0.3) and c.lam[-1] == pytest.approx(0.05)
    assert np.all(c.omega == 0.85)


def test_simulation_shapes():
    s = spurgear.simulate(spurgear.SpurPair(), 1.0, periods=10, samples_per_period=16)
    assert s.t.shape == (161,) and s.state.shape == (161, 2) and s.state.dtype == np.float64
    assert s.strobe.shape == (11, 2) and s.strobe_t.shape == (11,)
    assert np.array_equal(s.state[::16], s.strobe)
    assert np.all(np.diff(s.t) > 0)


def test_general_spur_pair_matches_spur_path():
    p = spurgear.SpurPair()
    a, b = spurgear.solve(p, 1.0), spurgear.solve(p.to_general(), 1.0)
    assert b.coeffs.shape == (1, 23)
    assert np.max(np.abs(a.coeffs - b.coeffs[0])) < 1e-12
    assert abs(a.x_max - b.x_max) < 1e-12 and a.regime == b.regime == "single_sided"


def test_idler_solve_frc_and_shoot():
    m = spurgear.Idler(**IDLER)
    assert m.dof == 2 and m.element_names == ["mesh1", "mesh2"] and m.mass.shape == (2, 2)
    # Newton from the linear guess is not reliable this deep in the impacts (a0 ~ 3.5 b):
    # start from the response continued up from 0.225, as `spurgear solve` does
    up = spurgear.frc(m, 0.225, 0.9)
    near = int(np.argmin(np.abs(up.omega - 0.9)))
    r = spurgear.solve(m, 0.9, guess=up.coeffs[near])
    assert r.coeffs.shape == (2, 23) and r.multipliers.shape == (4,)
    assert r.u_max.shape == (2,) and len(r.element_regimes) == 2
    assert r.time_series(np.zeros(3)).shape == (3, 2)
    c = spurgear.frc(m, 0.2, 0.45)
    k = len(c)
    grazing = [e for e in c.events if e.kind == "grazing"]
    assert grazing and {e.element for e in grazing} == {"mesh1", "mesh2"}
    assert all(e.u_max.shape == (2,) for e in grazing)
    assert c.u_max.shape == (k, 2) and c.multipliers.shape == (k, 4) and c.element_regimes.shape == (k, 2)
    assert c.coeffs.shape == (k, 46)
    o = spurgear.shoot(m, 0.9, y0=None)
    assert o.multipliers.shape == (4,) and o.monodromy.shape == (4, 4)
    assert abs(o.x_max - r.x_max) < 1e-4


def test_idler_solve_without_guess_refines_its_multipliers():
    m = spurgear.Idler(**IDLER)
    # no guess: Newton from the linear guess fails this deep in the impacts,
    # the response continued up from omega / 4 is the fallback (as `spurgear solve`)
    r = spurgear.solve(m, 0.9, harmonics=32)
    assert r.extra["multipliers_from"] == "refined switching times"
    assert r.extra["switching_shift"] > 0.0 and r.extra["refinement_failure"] is None
    series = np.sort_complex(r.extra["series_multipliers"])
    refined = np.sort_complex(r.multipliers)
    shot = np.sort_complex(spurgear.shoot(m, 0.9, y0=None).multipliers)
    # the refined multipliers are the shooting run's (measured 4.1e-9), the series' at N = 32 are not (2.2e-5)
    assert np.max(np.abs(refined - shot)) < 1e-6
    assert np.max(np.abs(series - shot)) > 10 * np.max(np.abs(refined - shot))


def test_general_model_by_hand():
    el = spurgear.Element("mesh", direction=[1.0], stiffness=1.0, gap=1.0, stiffness_harmonics=[(1, 0.05)])
    f = [spurgear.Forcing(j + 1, omega2_cos=[-((j + 1) ** 2) * fj]) for j, fj in enumerate([0.05, 0.02, 0.01])]
    m = spurgear.GeneralModel(mass=np.eye(1), damping=[[0.02]], load=np.array([0.9]), elements=[el], forcing=f)
    ref = spurgear.solve(spurgear.SpurPair(), 1.0)
    assert np.max(np.abs(spurgear.solve(m, 1.0).coeffs[0] - ref.coeffs)) < 1e-12
    assert m.with_param("mesh.gap", 0.5).get("mesh.gap") == 0.5


def test_geared_rotor_simulate():
    m = spurgear.GearedRotor(mass=[1.0, 2.0], inertia=[1e-3, 4e-3], base_radius=[0.03, 0.06],
                             bearing_stiffness=[1e8, 1e8], bearing_damping=[200.0, 200.0],
                             bearing_clearance=[0.0, 0.0], mesh_stiffness=2e8, stiffness_variation=2e7,
                             mesh_damping=100.0, backlash=2e-5, torque=[20.0, 40.0])
    assert m.dof == 3 and m.kind == "geared_rotor" and len(m.mapping) > 0
    s = spurgear.simulate(m, 0.8, periods=3, samples_per_period=10)
    assert s.state.shape == (31, 6) and s.strobe.shape == (4, 6)


def test_load_config(root):
    c = spurgear.load_config(root / "configs" / "baseline_frc.toml")
    assert c.model == spurgear.SpurPair() and c.harmonics == 11
    assert [s["kind"] for s in c.studies] == ["frc", "frc", "validate"]
    g = spurgear.load_config(root / "configs" / "idler.toml")
    assert isinstance(g.model, spurgear.GeneralModel) and g.model.kind == "idler"
    assert g.model.get("mesh2.phase1") == pytest.approx(1.2)


def test_run_config(tmp_path):
    cfg = tmp_path / "small.toml"
    cfg.write_text('[model]\nmu = 0.2\n[[study]]\nkind = "point"\nname = "one"\nomegas = [0.5, 1.0]\n')
    assert spurgear.run_config(cfg, tmp_path / "out") is True
    report = (tmp_path / "out" / "report.md").read_text()
    assert "no_impact" in report and "small.toml" in report


def test_run_config_child_errors_keep_their_type_and_field(tmp_path):
    # an error inside the child process of run_config comes back as the same exception
    from spurgear import _run_config_child

    with pytest.raises(spurgear.InputError) as e:
        _run_config_child(str(tmp_path / "missing.toml"), str(tmp_path / "out"), True, False)
    assert e.value.field == "path" and "missing.toml" in str(e.value)
    cfg = tmp_path / "small.toml"
    cfg.write_text('[model]\nmu = 0.2\n[[study]]\nkind = "point"\nname = "one"\nomegas = [0.5]\n')
    assert spurgear.run_config(cfg, tmp_path / "in", in_process=True) is True
    assert (tmp_path / "in" / "one.csv").read_text() == _run_and_read(cfg, tmp_path / "child")


def _run_and_read(cfg, out):
    assert spurgear.run_config(cfg, out) is True
    return (out / "one.csv").read_text()


def test_general_curve_reports_multiplier_test_jumps(root):
    # the idler config's fold cluster at Omega = 0.3405: the refined multipliers fail at
    # some points and the series' stand in, so the multiplier tests jump there; those
    # jumps are listed apart and none of them is reported as a period doubling
    g = spurgear.load_config(root / "configs" / "idler.toml")
    c = spurgear.frc(g.model, 0.2, 2.5)  # the cluster lies where the branch comes back from 0.53
    near = [j for j in c.test_jumps if abs(j.omega - 0.3405) < 1e-3]
    assert near and {j.test for j in near} <= {"period_doubling", "neimark_sacker"}
    assert all(isinstance(j.lam, float) for j in near)
    # the period doubling the cluster had before jumps were told apart (0.34048..) is gone
    assert not any(e.kind == "period_doubling" and abs(e.omega - 0.3405) < 1e-3 for e in c.events)
    assert spurgear.frc(spurgear.SpurPair(), 0.8, 1.0).test_jumps == []
