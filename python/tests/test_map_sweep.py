"""`map` and `sweep` equal, cell for cell and point for point, what `spurgear run`
writes for the same `map` and `sweep` studies (run here through `run_config`,
the function `spurgear run` calls), for the spur pair and the idler set."""

import csv
import math

import numpy as np
import pytest

import spurgear

SPUR_TOML = """
[model]
mu = 0.1
[solver]
harmonics = 11
[[study]]
kind = "map"
name = "m"
parameter = "f0"
from = 0.3
to = 1.5
rows = 5
omega_from = 0.5
omega_to = 1.7
columns = 6
[[study]]
kind = "sweep"
name = "s"
from = 0.6
to = 1.4
points = 6
"""

IDLER = dict(inertia=[2e-3, 1e-3, 4e-3], base_radius=[0.04, 0.03, 0.06], mesh_stiffness=[2e8, 1.5e8],
             stiffness_variation=[4e7, 3e7], mesh_phase=1.2, mesh_damping=[300.0, 250.0], input_torque=30.0,
             backlash=[2e-5, 2e-5])

IDLER_TOML = """
[model.idler]
inertia = [2e-3, 1e-3, 4e-3]
base_radius = [0.04, 0.03, 0.06]
mesh_stiffness = [2e8, 1.5e8]
stiffness_variation = [4e7, 3e7]
mesh_phase = 1.2
mesh_damping = [300.0, 250.0]
input_torque = 30.0
backlash = [2e-5, 2e-5]
[solver]
harmonics = 11
[[study]]
kind = "map"
name = "m"
parameter = "mesh2.phase1"
from = 0.0
to = 3.0
rows = 3
omega_from = 0.3
omega_to = 1.2
columns = 6
[[study]]
kind = "sweep"
name = "s"
from = 0.3
to = 0.9
points = 4
"""


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _same(a, b):
    """Equal to the last bit (NaN equal to NaN): the CSVs write floats losslessly."""
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.fixture(scope="module")
def spur_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("spur")
    (d / "c.toml").write_text(SPUR_TOML)
    assert spurgear.run_config(d / "c.toml", d / "out") is True
    return d / "out"


@pytest.fixture(scope="module")
def idler_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("idler")
    (d / "c.toml").write_text(IDLER_TOML)
    assert spurgear.run_config(d / "c.toml", d / "out") is True
    return d / "out"


def test_spur_map_equals_cli_cells(spur_run):
    m = spurgear.map(spurgear.SpurPair(mu=0.1), "f0", 0.3, 1.5, 5, 0.5, 1.7, 6)
    assert m.shape == (5, 6) and m.p.shape == (5,) and m.omega.shape == (6,)
    assert m.stable_count.dtype == np.int64 and m.max_peak_to_peak.dtype == np.float64
    assert m.stable_period2.dtype == np.bool_ and m.worst.dtype.kind == "U"
    assert m.element_names == ["mesh"] and m.element_worst.shape == (5, 6, 1)
    assert np.array_equal(m.worst_element == "mesh", m.worst != "none")
    want = _rows(spur_run / "m_cells.csv")
    assert len(want) == 30
    for w in want:
        i, j = int(w["row"]), int(w["col"])
        assert m.p[i] == float(w["p"]) and m.omega[j] == float(w["omega"])
        assert m.stable_count[i, j] == int(w["stable_count"])
        assert (m.worst[i, j], m.best[i, j]) == (w["worst_regime"], w["best_regime"])
        assert m.max_peak_to_peak[i, j] == float(w["max_peak_to_peak"])
        assert bool(m.stable_period2[i, j]) == (w["stable_period2"] == "true")
    # not a trivial map: several regimes and coexisting responses
    assert len(set(m.worst.ravel())) >= 3 and m.stable_count.max() >= 2
    got = [(b.row, b.p, b.kind, b.detail, b.omega) for b in m.boundary]
    bnd = _rows(spur_run / "m_boundary.csv")
    assert got == [(int(b["row"]), float(b["p"]), b["kind"], b["detail"], float(b["omega"])) for b in bnd]
    assert got


def test_idler_map_equals_cli_cells(idler_run):
    m = spurgear.map(spurgear.Idler(**IDLER), "mesh2.phase1", 0.0, 3.0, 3, 0.3, 1.2, 6)
    assert m.shape == (3, 6) and m.element_names == ["mesh1", "mesh2"]
    assert m.element_worst.shape == (3, 6, 2) and m.stable_count.dtype == np.int64
    assert m.best is None and m.boundary == []
    want = _rows(idler_run / "m_cells.csv")
    assert len(want) == 18
    for k, w in enumerate(want):
        i, j = int(w["row"]), k % 6
        assert m.p[i] == float(w["mesh2.phase1"]) and m.omega[j] == float(w["omega"])
        assert m.stable_count[i, j] == int(w["stable_count"])
        assert m.element_worst[i, j].tolist() == [w["mesh1_worst"], w["mesh2_worst"]]
        assert m.worst[i, j] == w["worst"]
    assert {"no_contact_loss", "single_sided", "none"} <= set(m.worst.ravel())
    # the worst element carries the worst regime
    for i, j in np.ndindex(*m.shape):
        e = m.worst_element[i, j]
        if m.worst[i, j] == "none":
            assert e == "" and m.stable_count[i, j] == 0
        else:
            assert m.element_worst[i, j, m.element_names.index(e)] == m.worst[i, j]
    assert set(m.worst_element.ravel()) >= {"mesh1", ""}


def test_map_is_not_star_exported():
    # `from spurgear import *` must not hide the builtin map
    assert "map" not in spurgear.__all__ and "sweep" in spurgear.__all__ and callable(spurgear.map)


def test_spur_sweep_equals_cli(spur_run):
    s = spurgear.sweep(spurgear.SpurPair(mu=0.1), 0.6, 1.4, 6)
    assert s.element_names == ["mesh"]
    want = _rows(spur_run / "s.csv")
    for name, br in (("up", s.up), ("down", s.down)):
        rows = [w for w in want if w["direction"] == name]
        assert len(br) == len(rows) == 6
        assert br.omega.dtype == np.float64 and br.order.dtype == np.int64 and br.settled.dtype == np.bool_
        assert br.u_max.shape == (6, 1) and np.array_equal(br.u_max[:, 0], br.x_max)
        assert br.omega.tolist() == [float(w["omega"]) for w in rows]
        assert br.x_max.tolist() == [float(w["x_max"]) for w in rows]
        assert br.x_min.tolist() == [float(w["x_min"]) for w in rows]
        assert br.order.tolist() == [0 if w["order"] == "none" else int(w["order"]) for w in rows]
        assert br.periods.tolist() == [int(w["periods"]) for w in rows]
        assert np.array_equal(br.settled, br.order > 0)
    assert np.array_equal(s.up.omega, s.down.omega[::-1])


def test_idler_sweep_equals_cli(idler_run):
    s = spurgear.sweep(spurgear.Idler(**IDLER), 0.3, 0.9, 4)
    want = _rows(idler_run / "s.csv")
    for name, br in (("up", s.up), ("down", s.down)):
        rows = [w for w in want if w["direction"] == name]
        assert len(br) == len(rows) == 4 and br.u_max.shape == br.u_min.shape == (4, 2)
        assert br.omega.tolist() == [float(w["omega"]) for w in rows]
        for k, e in enumerate(s.element_names):
            assert all(_same(a, float(w[f"{e}_u_max"])) for a, w in zip(br.u_max[:, k], rows))
            assert all(_same(a, float(w[f"{e}_u_min"])) for a, w in zip(br.u_min[:, k], rows))
        assert np.all(br.order >= 0) and np.array_equal(br.settled, br.order > 0)
    # on this grid each direction has a frequency that does not settle within
    # the 1500 periods of a generic sweep (the envelope is compared then)
    for br in (s.up, s.down):
        assert not br.settled.all() and br.periods.max() == 1500 and br.settled.any()


def test_sweep_one_direction():
    s = spurgear.sweep(spurgear.SpurPair(), 1.2, 0.8, 3, direction="down")
    assert s.up is None and s.down.omega.tolist() == [1.2, 1.0, 0.8]


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: spurgear.map(spurgear.SpurPair(), "f0", 0.3, 1.5, 0, 0.5, 1.7, 6), "rows"),
        (lambda: spurgear.map(spurgear.SpurPair(), "f0", 0.3, 1.5, 3, 0.5, 1.7, 1), "columns"),
        (lambda: spurgear.map(spurgear.SpurPair(), "omega", 0.3, 1.5, 3, 0.5, 1.7, 6), "parameter"),
        (lambda: spurgear.map(spurgear.SpurPair(), "mu", -1.0, 1.5, 3, 0.5, 1.7, 6), "from_"),
        (lambda: spurgear.map(spurgear.SpurPair(), "f0", 0.3, 1.5, 3, 0.5, 500.0, 6), "omega_to"),
        (lambda: spurgear.map(spurgear.SpurPair(), "f0", 0.3, 1.5, 3, 1.7, 0.5, 6), "omega_to"),
        (lambda: spurgear.map(spurgear.SpurPair(), "f0", 0.3, 1.5, 3, 0.5, 1.7, 6, harmonics=0), "harmonics"),
        (lambda: spurgear.map(spurgear.Idler(**IDLER), "mesh9.gap", 0.3, 1.5, 3, 0.5, 1.7, 6), "parameter"),
        (lambda: spurgear.map(spurgear.Idler(**IDLER), "omega", 0.3, 1.5, 3, 0.5, 1.7, 6), "parameter"),
        (lambda: spurgear.sweep(spurgear.SpurPair(), 0.5, 1.5, 1), "points"),
        (lambda: spurgear.sweep(spurgear.SpurPair(), 0.5, 1.5, 5, direction="sideways"), "direction"),
        (lambda: spurgear.sweep(spurgear.SpurPair(), 0.001, 1.5, 5), "omega_from"),
        (lambda: spurgear.sweep("not a model", 0.5, 1.5, 5), "model"),
    ],
)
def test_bad_map_and_sweep_input(call, field):
    with pytest.raises(spurgear.InputError) as e:
        call()
    assert e.value.field == field
