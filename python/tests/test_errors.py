"""Bad input raises InputError (a ValueError) naming the field; failures are typed."""

import math

import numpy as np
import pytest

import spurgear
from spurgear import ConvergenceError, InputError, SolverError


def field_of(excinfo):
    return excinfo.value.field


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"mu": -1.0}, "mu"),
        ({"eps": 0.7}, "eps"),
        ({"backlash": 0.0}, "backlash"),
        ({"f0": math.nan}, "f0"),
        ({"ste": [0.05, math.inf]}, "ste[1]"),
        ({"ste": [0.0] * 65}, "ste"),
    ],
)
def test_spur_pair_fields(kwargs, field):
    with pytest.raises(InputError) as e:
        spurgear.SpurPair(**kwargs)
    assert field_of(e) == field
    assert field in str(e.value)
    assert isinstance(e.value, ValueError)


def test_from_physical_names_the_field():
    good = dict(inertia_a=1e-3, inertia_b=2e-3, radius_a=0.03, radius_b=0.05, mesh_stiffness=2e8,
                stiffness_variation=2e7, damping=50.0, torque_a=10.0, backlash=2e-5)
    p = spurgear.SpurPair.from_physical(**good)
    assert p.eps == pytest.approx(0.05) and p.backlash == 1.0 and p.natural_frequency > 0
    with pytest.raises(InputError) as e:
        spurgear.SpurPair.from_physical(**{**good, "radius_b": -1.0})
    assert field_of(e) == "radius_b"


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda p: spurgear.solve(p, 500.0), "omega"),
        (lambda p: spurgear.solve(p, 1.0, harmonics=0), "harmonics"),
        (lambda p: spurgear.solve(p, 1.0, harmonics=513), "harmonics"),
        (lambda p: spurgear.solve(p, 1.0, nu=17), "nu"),
        (lambda p: spurgear.solve(p, 1.0, guess=[1.0, 2.0]), "guess"),
        (lambda p: spurgear.solve("not a model", 1.0), "model"),
        (lambda p: spurgear.frc(p, 1.0, 1.0), "from_"),
        (lambda p: spurgear.frc(p, 0.2, 200.0), "to"),
        (lambda p: spurgear.param(p, "nope", 1.0, 0.1, 0.2), "parameter"),
        (lambda p: spurgear.param(p, "mu", 1.0, 0.2, -0.1), "to"),
        (lambda p: spurgear.frc(p, 0.5, 1.5, monitor_threads=17), "monitor_threads"),
        (lambda p: spurgear.frc(p, 0.5, 1.5, monitor_threads=-1), "monitor_threads"),
        (lambda p: spurgear.frc(p, 0.5, 1.5, max_step=0.0), "max_step"),
        (lambda p: spurgear.frc(p, 0.5, 1.5, max_step=float("nan")), "max_step"),
        (lambda p: spurgear.map(p, "mu", 0.1, 0.3, 2, 0.8, 1.2, 3, max_step=2.0), "max_step"),
        (lambda p: spurgear.simulate(p, 1.0, periods=0), "periods"),
        (lambda p: spurgear.simulate(p, 1.0, rtol=-1.0), "rtol"),
        (lambda p: spurgear.simulate(p, 1.0, y0=[1.0]), "y0"),
        (lambda p: spurgear.steady_state(p, 0.001), "omega"),
    ],
)
def test_call_fields(call, field):
    with pytest.raises(InputError) as e:
        call(spurgear.SpurPair())
    assert field_of(e) == field


def test_general_model_fields():
    el = spurgear.Element("mesh", direction=[0.0, 0.0], stiffness=1.0, gap=1.0)
    with pytest.raises(InputError) as e:
        spurgear.GeneralModel(mass=np.eye(2), load=[0.5, 0.0], elements=[el])
    assert field_of(e) == "element[0].direction"
    with pytest.raises(InputError) as e:
        spurgear.GeneralModel(mass=np.eye(2), load=[0.5])
    assert field_of(e) == "load"
    m = spurgear.Idler(**IDLER)
    with pytest.raises(InputError) as e:
        spurgear.param(m, "mesh9.gap", 0.9, 0.5, 1.0)
    assert field_of(e) == "parameter"


def test_named_model_fields():
    with pytest.raises(InputError) as e:
        spurgear.Idler(**{**IDLER, "inertia": [2e-3, -1e-3, 4e-3]})
    assert field_of(e) == "inertia[1]"


def test_config_errors(tmp_path, root):
    with pytest.raises(InputError) as e:
        spurgear.load_config(tmp_path / "missing.toml")
    assert field_of(e) == "path"
    bad = tmp_path / "bad.toml"
    bad.write_text('[model]\nmu = -0.5\n[[study]]\nkind = "point"\nname = "p"\nomegas = [0.5]\n')
    with pytest.raises(InputError) as e:
        spurgear.load_config(bad)
    assert field_of(e) == "model.mu"
    assert "bad.toml" in str(e.value)


def test_convergence_errors():
    # a zero guess inside the backlash: a singular Jacobian at iteration 0
    with pytest.raises(ConvergenceError):
        spurgear.solve(spurgear.SpurPair(), 1.0, guess=np.zeros(23))
    with pytest.raises(ConvergenceError) as e:
        spurgear.steady_state(spurgear.SpurPair(), 1.0, periods=2)
    assert isinstance(e.value, SolverError) and isinstance(e.value, RuntimeError)
    assert "not periodic" in str(e.value)


IDLER = dict(inertia=[2e-3, 1e-3, 4e-3], base_radius=[0.04, 0.03, 0.06], mesh_stiffness=[2e8, 1.5e8],
             stiffness_variation=[6e7, 3.6e7], mesh_phase=1.2, mesh_damping=[150.0, 120.0], input_torque=30.0,
             backlash=[2e-5, 2e-5], ste=([(1, 6e-6, 0.0)], [(1, 0.0, 5e-6)]))
