"""spurgear: exact harmonic balance (IHBM) and RK45 for gears with backlash.

The Rust toolkit of this repository from Python, with numpy arrays.

Models
    ``SpurPair`` (the paper's dimensionless spur pair), ``SpurPair.from_physical``,
    ``GeneralModel`` (any piecewise-linear model: mass, damping, stiffness,
    ``Element`` clearances, ``Forcing``), ``Idler`` and ``GearedRotor`` (physical
    units, mapped onto a ``GeneralModel``), ``load_config`` (a TOML config).
Harmonic balance
    ``solve`` (one periodic orbit with Floquet stability), ``frc`` (a
    frequency-response curve by continuation, with fold / period-doubling /
    Neimark-Sacker / grazing events), ``param`` (continuation in a model parameter).
Time domain
    ``simulate`` (transient RK45 run), ``steady_state``, ``shoot``, ``sweep``
    (RK45 steady states up and down a frequency grid: hysteresis).
Design maps
    ``map`` (impact-regime cells over ``(parameter, omega)``, the ``map`` study;
    call it as ``spurgear.map``: it is left out of ``from spurgear import *``,
    which would hide the builtin ``map``).
Configs
    ``run_config`` (what ``spurgear run CONFIG --out DIR`` does).

All quantities are dimensionless as in the CLI: ``omega`` is the mesh
frequency over the natural frequency, ``x`` the dynamic transmission error in
the model's length unit. Every call releases the GIL and can be interrupted
with Ctrl-C (``KeyboardInterrupt``). Bad input raises ``InputError`` (a
``ValueError``) whose ``field`` names the field; non-convergence raises
``ConvergenceError``; other failures ``SolverError`` (a ``RuntimeError``).

Example::

    import spurgear
    curve = spurgear.frc(spurgear.SpurPair(), 0.2, 2.0)
    for e in curve.events:
        if e.kind == "fold":
            print(f"{e.detail} at Omega = {e.omega:.6f}")
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _spurgear
from ._spurgear import (
    ConvergenceError,
    Element,
    Forcing,
    GearedRotor,
    GeneralModel,
    Idler,
    InputError,
    SolverError,
    SpurPair,
)

__all__ = [
    "SpurPair",
    "GeneralModel",
    "Element",
    "Forcing",
    "Idler",
    "GearedRotor",
    "Config",
    "load_config",
    "Solution",
    "Curve",
    "Event",
    "TestJump",
    "Simulation",
    "SteadyState",
    "Orbit",
    "solve",
    "frc",
    "param",
    "simulate",
    "steady_state",
    "shoot",
    "Sweep",
    "SweepBranch",
    "sweep",
    "DesignMap",
    "BoundaryPoint",
    "run_config",
    "InputError",
    "ConvergenceError",
    "SolverError",
]

__version__ = "0.1.0"

Model = Union[SpurPair, GeneralModel]
PathLike = Union[str, "os.PathLike[str]"]


def _series(coeffs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Evaluate series ``[a0, a1..aN, b1..bN]`` (last axis of ``coeffs``) at slow times ``tau``."""
    n = (coeffs.shape[-1] - 1) // 2
    arg = np.multiply.outer(tau, np.arange(1, n + 1))
    c, s = np.cos(arg), np.sin(arg)
    if coeffs.ndim == 1:
        return coeffs[0] + c @ coeffs[1 : n + 1] + s @ coeffs[n + 1 :]
    return coeffs[:, 0] + c @ coeffs[:, 1 : n + 1].T + s @ coeffs[:, n + 1 :].T


@dataclass(frozen=True)
class Solution:
    """One periodic orbit from harmonic balance (``solve``).

    Attributes:
        omega, nu, harmonics: frequency, subharmonic order and number of harmonics ``N``.
        coeffs: float64 Fourier coefficients ``[a0, a1..aN, b1..bN]`` in slow time
            ``tau = omega t / nu``: shape ``(2N+1,)`` for a ``SpurPair``,
            ``(n, 2N+1)`` (one row per coordinate) for a ``GeneralModel``.
        x_max, x_min, regime: extrema and impact regime (``no_impact``,
            ``single_sided``, ``double_sided``) of ``x`` for a spur pair; for a
            general model those of the first element's deflection.
        multipliers: complex128 Floquet multipliers, shape ``(2,)`` or ``(2n,)``,
            largest modulus first. For a general model they are computed on the
            switching times refined on the exact piecewise-linear flow
            (``extra["multipliers_from"]``; the series' own in
            ``extra["series_multipliers"]``, the largest switching-time move in
            ``extra["switching_shift"]``, the refined orbit's extrema per element
            in ``extra["refined_u_max"]``, ``extra["refined_u_min"]``).
        stable: all multipliers inside the unit circle.
        residual, iterations: final Newton residual and iteration count.
        element_names, u_max, u_min, element_regimes: per element (general
            models; for a spur pair the one element ``mesh``), ``u_*`` float64 ``(n_elements,)``.
        extra: every other value the solver reports (``mean``, ``tau_max``, ...).
    """

    omega: float
    nu: int
    harmonics: int
    coeffs: np.ndarray
    x_max: float
    x_min: float
    regime: str
    multipliers: np.ndarray
    stable: bool
    residual: float
    iterations: int
    element_names: List[str]
    u_max: np.ndarray
    u_min: np.ndarray
    element_regimes: List[str]
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def period(self) -> float:
        """Period of the orbit in dimensionless time, ``2 pi nu / omega``."""
        return 2.0 * np.pi * self.nu / self.omega

    def time_series(self, t: Union[float, Sequence[float], np.ndarray]) -> np.ndarray:
        """The orbit at times ``t`` (dimensionless time, not ``tau``).

        Returns float64 of shape ``t.shape`` for a spur pair (``x(t)``) and
        ``t.shape + (n,)`` for a general model (all coordinates).
        """
        tt = np.asarray(t, dtype=np.float64)
        tau = tt * (self.omega / self.nu)
        return _series(self.coeffs, tau)


def _solution(d: Dict[str, Any]) -> Solution:
    keys = {"omega", "nu", "harmonics", "coeffs", "multipliers", "stable", "residual", "iterations"}
    common = {k: d[k] for k in keys}
    if d["kind"] == "spur":
        per = dict(element_names=["mesh"], u_max=np.array([d["x_max"]]), u_min=np.array([d["x_min"]]),
                   element_regimes=[d["regime"]], x_max=d["x_max"], x_min=d["x_min"], regime=d["regime"])
    else:
        per = dict(element_names=d["element_names"], u_max=d["u_max"], u_min=d["u_min"],
                   element_regimes=d["element_regimes"], x_max=float(d["u_max"][0]),
                   x_min=float(d["u_min"][0]), regime=d["element_regimes"][0])
    extra = {k: v for k, v in d.items() if k not in keys and k not in per and k != "kind"}
    return Solution(**common, **per, extra=extra)


def solve(model: Model, omega: float, harmonics: int = 11, nu: int = 1,
          guess: Optional[Sequence[float]] = None) -> Solution:
    """One periodic response at frequency ``omega`` by IHBM, with its Floquet stability.

    Args:
        model: a ``SpurPair`` (spur solver, equal to ``spurgear solve --json`` to
            the last bit) or a ``GeneralModel`` (generic solver).
        omega: mesh frequency, 0.01..=100.
        harmonics: number of harmonics ``N``, 1..=512.
        nu: subharmonic order (orbits of ``nu`` forcing periods), 1..=16.
        guess: initial coefficients (the layout of ``Solution.coeffs``, flattened);
            default: the linear full-contact solution, and for a general model
            where Newton fails from it, the response continued up from ``omega / 4``.

    Raises:
        InputError: a bad argument (``field`` names it); ConvergenceError: Newton failed.
    """
    g = None if guess is None else [float(v) for v in np.ravel(guess)]
    return _solution(_spurgear.solve_raw(model, float(omega), int(harmonics), int(nu), g))


@dataclass(frozen=True)
class Event:
    """A located event on a curve.

    Attributes:
        kind: ``fold``, ``period_doubling``, ``neimark_sacker`` or ``grazing``.
        detail: ``jump_up`` / ``jump_down`` for folds, ``x_min = -b`` etc. for grazing.
        element: the element that grazes (general models), else ``None``.
        lam: value of the continuation parameter (``omega`` on an FRC).
        omega: the frequency.
        x_max, x_min: extrema (spur pair; first element for general models).
        coeffs: float64 coefficients at the event, shape ``(dim,)``.
        u_max, u_min: per-element extrema (general models), else ``None``.
    """

    kind: str
    detail: str
    element: Optional[str]
    lam: float
    omega: float
    x_max: float
    x_min: float
    coeffs: np.ndarray
    u_max: Optional[np.ndarray] = None
    u_min: Optional[np.ndarray] = None


def _event(d: Dict[str, Any]) -> Event:
    if "u_max" in d:
        return Event(d["kind"], d["detail"], d["element"], d["lambda"], d["omega"], float(d["u_max"][0]),
                     float(d["u_min"][0]), d["coeffs"], d["u_max"], d["u_min"])
    return Event(d["kind"], d["detail"], d["element"], d["lambda"], d["omega"], d["x_max"], d["x_min"], d["coeffs"])


@dataclass(frozen=True)
class TestJump:
    """Where a multiplier test (``test``: ``period_doubling`` or ``neimark_sacker``)
    changed sign by a jump instead of passing through zero (general models): no
    multiplier passes -1 or the unit circle there, so it is no event. Such jumps
    arise where the refined multipliers give way to the series' (next to folds)
    and at corners of the branch; the stability right at them is uncertain."""

    __test__ = False  # not a pytest class
    test: str
    lam: float
    omega: float


@dataclass(frozen=True)
class Curve:
    """A curve traced by pseudo-arclength continuation (``frc``, ``param``); ``k`` points.

    Columns (numpy arrays of length ``k`` unless stated):
        lam: continuation parameter (float64); omega: frequency (float64);
        x_max, x_min: extrema (float64; general models: first element);
        a0: mean of ``x`` (general models: of the first coordinate);
        stable: bool; regime: str array (``no_impact``, ...; general: first element);
        multipliers: complex128 ``(k, 2)`` or ``(k, 2n)``;
        coeffs: float64 ``(k, dim)`` (``dim = 2N+1`` or ``n (2N+1)``);
        u_max, u_min: float64 ``(k, n_elements)`` per element;
        element_regimes: str ``(k, n_elements)``.
    Also: ``events`` (list of ``Event``), ``element_names``, ``parameter``,
    ``harmonics``, ``nu``, ``stop`` (why the continuation ended), and
    ``test_jumps`` (list of ``TestJump``; general models, empty for the spur pair).
    """

    parameter: str
    harmonics: int
    nu: int
    lam: np.ndarray
    omega: np.ndarray
    x_max: np.ndarray
    x_min: np.ndarray
    a0: np.ndarray
    stable: np.ndarray
    regime: np.ndarray
    multipliers: np.ndarray
    coeffs: np.ndarray
    element_names: List[str]
    u_max: np.ndarray
    u_min: np.ndarray
    element_regimes: np.ndarray
    events: List[Event]
    stop: str
    test_jumps: List[TestJump] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.lam)

    def folds(self) -> List[Event]:
        """The fold events (turning points: the jumps of a sweep)."""
        return [e for e in self.events if e.kind == "fold"]


def _curve(d: Dict[str, Any]) -> Curve:
    ev = [_event(e) for e in d["events"]]
    common = dict(parameter=d["parameter"], harmonics=d["harmonics"], nu=d["nu"], lam=d["lambda"],
                  omega=d["omega"], stable=d["stable"], multipliers=d["multipliers"], coeffs=d["coeffs"],
                  events=ev, stop=d["stop"])
    if d["kind"] == "spur":
        reg = np.array(d["regime"], dtype=str)
        return Curve(**common, x_max=d["x_max"], x_min=d["x_min"], a0=d["a0"], regime=reg,
                     element_names=["mesh"], u_max=d["x_max"][:, None], u_min=d["x_min"][:, None],
                     element_regimes=reg[:, None])
    k = len(d["lambda"])
    er = np.array(d["element_regimes"], dtype=str).reshape(k, len(d["element_names"]))
    a0 = d["coeffs"][:, 0] if k else np.zeros(0)
    jumps = [TestJump(j["test"], j["lambda"], j["omega"]) for j in d.get("test_jumps", [])]
    return Curve(**common, x_max=d["u_max"][:, 0], x_min=d["u_min"][:, 0], a0=a0,
                 regime=er[:, 0], element_names=d["element_names"], u_max=d["u_max"], u_min=d["u_min"],
                 element_regimes=er, test_jumps=jumps)


def frc(model: Model, omega_from: float, omega_to: float, harmonics: int = 11, nu: int = 1,
        guess: Optional[Sequence[float]] = None, monitor_threads: Optional[int] = None,
        max_step: Optional[float] = None) -> Curve:
    """The frequency-response curve over ``[omega_from, omega_to]`` by continuation.

    Folds, period doublings, Neimark-Sacker points (general models) and grazing
    (impact-regime boundaries) are located as ``Curve.events``. For a general
    model every point's multipliers are computed on switching times refined on
    the exact piecewise-linear flow (as the studies' default). For a
    ``SpurPair`` the curve equals ``spurgear frc --from A --to B --json`` to the
    last bit. Ctrl-C stops the continuation at its next point.

    ``monitor_threads``: threads that compute the multipliers and locate the
    events while the continuation runs ahead (default one, two for a general
    model's refined multipliers; ``0`` traces sequentially, for a notebook on
    one core). The same points either way, multipliers and events to rounding.

    ``max_step``: the largest continuation step, in 0.001..=1 (default 0.1, as
    ``[solver] max_step``). Two zeros of a test closer than a step can hide
    between the points; a shorter step resolves narrower windows.

    Raises:
        InputError: a frequency out of 0.01..=100, an empty range, bad ``harmonics``/``nu``/``monitor_threads``/``max_step``;
        ConvergenceError: the start point did not converge.
    """
    g = None if guess is None else [float(v) for v in np.ravel(guess)]
    d = _spurgear.trace_raw(model, "omega", float("nan"), float(omega_from), float(omega_to), int(harmonics),
                            int(nu), g, _threads(monitor_threads), _optional_float(max_step))
    return _curve(d)


def _threads(monitor_threads: Optional[int]) -> Optional[int]:
    """``monitor_threads`` for the binding: ``None`` or a count (``InputError`` if negative)."""
    if monitor_threads is None:
        return None
    t = int(monitor_threads)
    if t < 0:
        err = InputError(f"monitor_threads = {t}: must be in 0..=16")
        err.field = "monitor_threads"
        raise err
    return t


def _optional_float(v: Optional[float]) -> Optional[float]:
    """An optional number for the binding: ``None`` or a float (the binding checks its range)."""
    return None if v is None else float(v)


def param(model: Model, parameter: str, omega: float, from_: float, to: float, harmonics: int = 11,
          nu: int = 1, guess: Optional[Sequence[float]] = None, monitor_threads: Optional[int] = None,
          max_step: Optional[float] = None) -> Curve:
    """Continuation in a model parameter from ``from_`` to ``to`` at fixed ``omega``.

    ``parameter``: for a ``SpurPair`` ``mu``, ``f0``, ``eps``, ``backlash``,
    ``ste1``..; for a ``GeneralModel`` any addressable name (``load[0]``,
    ``mesh1.gap``, ``mass[0][1]``, ``ste.mesh.cos1``, ...). Both range ends must
    be valid values (``InputError`` naming ``from_`` or ``to`` otherwise). Ctrl-C stops the
    continuation at its next point. ``monitor_threads`` and ``max_step`` as for ``frc``.
    """
    g = None if guess is None else [float(v) for v in np.ravel(guess)]
    d = _spurgear.trace_raw(model, str(parameter), float(omega), float(from_), float(to), int(harmonics),
                            int(nu), g, _threads(monitor_threads), _optional_float(max_step))
    return _curve(d)


@dataclass(frozen=True)
class Simulation:
    """A transient RK45 run (``simulate``) of ``periods`` forcing periods.

    Attributes:
        t: float64 ``(m,)`` sample times, ``m = periods * samples_per_period + 1``.
        state: float64 ``(m, 2n)``: ``(q, q')`` at each time (``(x, v)`` for a spur pair).
        strobe_t: float64 ``(periods + 1,)`` stroboscopic times ``k 2 pi / omega``.
        strobe: float64 ``(periods + 1, 2n)`` states at those times (the first is ``y0``).
    """

    t: np.ndarray
    state: np.ndarray
    strobe_t: np.ndarray
    strobe: np.ndarray


def simulate(model: Model, omega: float, periods: int = 200, samples_per_period: int = 64,
             rtol: float = 1e-10, atol: float = 1e-12, y0: Optional[Sequence[float]] = None) -> Simulation:
    """Integrate the model for ``periods`` forcing periods with event-located RK45.

    ``y0``: initial ``(q, q')``; default the static equilibrium in full contact
    (``[b + f0, 0]`` for the spur pair, as ``spurgear simulate``). The run is
    period by period as the steady-state search, so ``strobe`` equals its
    stroboscopic samples. Ctrl-C stops it between two periods.
    """
    y = None if y0 is None else [float(v) for v in y0]
    d = _spurgear.simulate_raw(model, float(omega), int(periods), int(samples_per_period), float(rtol),
                               float(atol), y)
    return Simulation(d["t"], d["state"], d["strobe_t"], d["strobe"])


@dataclass(frozen=True)
class SteadyState:
    """A steady periodic response found by transient integration (``steady_state``).

    Attributes:
        order: orbit period in forcing periods; periods_integrated: transient length.
        y: float64 ``(2n,)`` state at the final stroboscopic time.
        strobe: float64 ``(order, 2n)`` the last ``order`` stroboscopic points.
        x_max, x_min, regime: spur pair (general models: first element).
        u_max, u_min: float64 ``(n_elements,)`` (general models; spur pair: ``[x_max]``).
    """

    order: int
    periods_integrated: int
    y: np.ndarray
    strobe: np.ndarray
    x_max: float
    x_min: float
    regime: Optional[str]
    u_max: np.ndarray
    u_min: np.ndarray


def steady_state(model: Model, omega: float, periods: int = 2000, rtol: float = 1e-10, atol: float = 1e-12,
                 y0: Optional[Sequence[float]] = None) -> SteadyState:
    """Integrate until the stroboscopic map repeats (a period-``order`` orbit), as ``spurgear simulate``.

    Raises ``ConvergenceError`` when no periodic orbit is found within ``periods``.
    For a general model Ctrl-C stops the integration between two periods.
    """
    y = None if y0 is None else [float(v) for v in y0]
    d = _spurgear.steady_state_raw(model, float(omega), int(periods), float(rtol), float(atol), y)
    if "x_max" in d:
        return SteadyState(d["order"], d["periods_integrated"], d["y"], d["strobe"], d["x_max"], d["x_min"],
                           d["regime"], np.array([d["x_max"]]), np.array([d["x_min"]]))
    return SteadyState(d["order"], d["periods_integrated"], d["y"], d["strobe"], float(d["u_max"][0]),
                       float(d["u_min"][0]), None, d["u_max"], d["u_min"])


@dataclass(frozen=True)
class Orbit:
    """A periodic orbit from Newton shooting (``shoot``), stable or not.

    Attributes:
        multipliers: complex128 ``(2n,)``, largest modulus first; stable: all inside the unit circle.
        monodromy: float64 ``(2n, 2n)``; iterations, residual: of the Newton iteration.
        x_max, x_min: spur pair (general models: first element);
        extra: ``y0``, ``coeffs`` (spur), ``u_max``, ``u_min``, ``q_max``, ``q_min``,
        ``liouville_error`` (general models).
    """

    multipliers: np.ndarray
    stable: bool
    monodromy: np.ndarray
    iterations: int
    residual: float
    x_max: float
    x_min: float
    extra: Dict[str, Any] = field(default_factory=dict, repr=False)


def shoot(model: Model, omega: float, nu: int = 1, y0: Optional[Sequence[float]] = None, harmonics: int = 32,
          rtol: float = 1e-12, atol: float = 1e-13) -> Orbit:
    """Newton shooting for a period-``nu`` orbit from ``y0`` (default: the steady state's state).

    For a general model Ctrl-C stops the steady-state search between two periods."""
    y = None if y0 is None else [float(v) for v in y0]
    d = _spurgear.shoot_raw(model, float(omega), int(nu), y, int(harmonics), float(rtol), float(atol))
    x_max = d["x_max"] if "x_max" in d else float(d["u_max"][0])
    x_min = d["x_min"] if "x_min" in d else float(d["u_min"][0])
    main = {"multipliers", "stable", "monodromy", "iterations", "residual", "x_max", "x_min"}
    return Orbit(d["multipliers"], d["stable"], d["monodromy"], d["iterations"], d["residual"], x_max, x_min,
                 {k: v for k, v in d.items() if k not in main})


@dataclass(frozen=True)
class SweepBranch:
    """One direction of an RK45 sweep (``sweep``): ``k`` frequencies in the order swept.

    Columns (numpy arrays of length ``k`` unless stated):
        omega: float64 frequencies; x_max, x_min: float64 extrema of ``x`` (spur
        pair; general models: of the first element's deflection);
        u_max, u_min: float64 ``(k, n_elements)`` per element (spur pair: ``(k, 1)``);
        order: int64 period multiple of the settled response (``0``: did not settle,
        then the extrema are the envelope of the last periods integrated);
        settled: bool, ``order > 0``; periods: int64 forcing periods integrated
        (general models: ``0`` where the integration failed, extrema NaN).
    """

    omega: np.ndarray
    x_max: np.ndarray
    x_min: np.ndarray
    u_max: np.ndarray
    u_min: np.ndarray
    order: np.ndarray
    settled: np.ndarray
    periods: np.ndarray

    def __len__(self) -> int:
        return len(self.omega)


@dataclass(frozen=True)
class Sweep:
    """An RK45 sweep up and/or down (``sweep``): ``up`` and ``down`` are
    ``SweepBranch`` or ``None`` (direction not swept); ``element_names`` the
    columns of ``u_max``/``u_min`` (``["mesh"]`` for a spur pair)."""

    element_names: List[str]
    up: Optional[SweepBranch]
    down: Optional[SweepBranch]


def _sweep_branch(d: Optional[Dict[str, Any]]) -> Optional[SweepBranch]:
    if d is None:
        return None
    return SweepBranch(d["omega"], d["u_max"][:, 0], d["u_min"][:, 0], d["u_max"], d["u_min"], d["order"],
                       d["settled"], d["periods"])


def sweep(model: Model, omega_from: float, omega_to: float, points: int, direction: str = "both") -> Sweep:
    """RK45 steady states over ``points`` equally spaced frequencies between
    ``omega_from`` and ``omega_to``, each started from the previous one's end
    state (the first from the static equilibrium): the ``sweep`` study of
    ``spurgear run``, with its settings and grid (``up``: ascending, ``down``:
    the same frequencies descending). Two directions ending on different
    responses show hysteresis (coexisting attractors).

    The spur pair runs ``gearsim::sweep`` (RK45 rtol 1e-9, settled to 1e-7,
    at most 20000 periods per frequency); general models the generic sweep of
    the configs (settled to 1e-7 within 1500 periods). Both directions run in
    parallel; Ctrl-C stops the sweep.

    Args:
        direction: ``up``, ``down`` or ``both``.
        points: 2..=2000.

    Raises:
        InputError: a frequency out of 0.01..=100, an empty range, bad ``points``/``direction``.
    """
    d = _spurgear.sweep_raw(model, float(omega_from), float(omega_to), int(points), str(direction))
    return Sweep(d["element_names"], _sweep_branch(d["up"]), _sweep_branch(d["down"]))


@dataclass(frozen=True)
class BoundaryPoint:
    """A located fold or grazing event of a map row (spur pair): row index, parameter
    value ``p``, ``kind`` (``fold``/``grazing``), ``detail`` and frequency ``omega``."""

    row: int
    p: float
    kind: str
    detail: str
    omega: float


@dataclass(frozen=True)
class DesignMap:
    """A design map (``map``): ``rows x columns`` cells over ``(parameter, omega)``.

    Each row is the frequency-response curve at one parameter value; a cell
    collects every stable branch segment that crosses its frequency (coexisting
    responses counted).

    Attributes:
        parameter: the row parameter; p: float64 ``(rows,)``; omega: float64 ``(columns,)``.
        stable_count: int64 ``(rows, columns)`` number of stable responses.
        worst: str ``(rows, columns)`` worst regime among the stable responses
            (``none`` where there is none). Spur pair: ``no_impact``,
            ``single_sided``, ``double_sided``; general models: the worst
            over the elements of ``no_contact_loss``, ``single_sided``,
            ``double_sided``, ``no_contact`` (the CLI's ``worst`` column).
        element_names: element names (``["mesh"]`` for a spur pair).
        element_worst: str ``(rows, columns, n_elements)`` worst regime per element.
        worst_element: str ``(rows, columns)`` the (first) element whose regime is
            ``worst`` (``""`` where there is no stable response).
        best: str ``(rows, columns)`` best regime (spur pair; ``None`` otherwise).
        max_peak_to_peak: float64 ``(rows, columns)`` largest ``x_max - x_min``
            (spur pair; ``None`` otherwise).
        stable_period2: bool ``(rows, columns)`` a stable period-2 response
            exists (spur pair; ``None`` otherwise).
        boundary: the rows' fold and grazing events (``BoundaryPoint``; spur pair).
    """

    parameter: str
    p: np.ndarray
    omega: np.ndarray
    stable_count: np.ndarray
    worst: np.ndarray
    element_names: List[str]
    element_worst: np.ndarray
    worst_element: np.ndarray
    best: Optional[np.ndarray]
    max_peak_to_peak: Optional[np.ndarray]
    stable_period2: Optional[np.ndarray]
    boundary: List[BoundaryPoint]

    @property
    def shape(self) -> tuple:
        """``(rows, columns)``."""
        return self.stable_count.shape


def map(model: Model, parameter: str, from_: float, to: float, rows: int, omega_from: float, omega_to: float,
        columns: int, harmonics: int = 11, nu: int = 1, amplitude_limit: Optional[float] = None,
        max_step: Optional[float] = None) -> DesignMap:
    """A design map: impact regimes over ``rows`` values of ``parameter`` (from
    ``from_`` to ``to``) and ``columns`` frequencies (``omega_from`` to ``omega_to``).

    The ``map`` study of ``spurgear run`` computed by the same library code:
    the cells equal its ``NAME_cells.csv`` (``[solver] harmonics``, ``nu``,
    ``amplitude_limit``, ``max_step`` are the arguments here). The rows run in parallel;
    Ctrl-C stops the map before its next row. The boundary curves of the CLI's
    map (two-parameter continuation) are not computed here.

    ``parameter``: spur pair ``mu``, ``f0``, ``eps``, ``backlash``, ``ste1``..;
    general models any addressable name but ``omega`` (``load[0]``, ``mesh1.gap``, ...).

    Raises:
        InputError: bad ``rows`` (1..=1000), ``columns`` (2..=4000), frequencies,
        range ends (``from_``, ``to``), ``parameter``, ``harmonics``/``nu``, ``max_step``.
    """
    d = _spurgear.map_raw(model, str(parameter), float(from_), float(to), int(rows), float(omega_from),
                          float(omega_to), int(columns), int(harmonics), int(nu),
                          _optional_float(amplitude_limit), _optional_float(max_step))
    r, c = d["stable_count"].shape
    worst = np.array(d["worst"], dtype=str).reshape(r, c)
    ne = len(d["element_names"])
    bnd = [BoundaryPoint(b["row"], b["p"], b["kind"], b["detail"], b["omega"]) for b in d["boundary"]]
    spur = d["kind"] == "spur"
    per = worst[:, :, None] if spur else np.array(d["element_worst"], dtype=str).reshape(r, c, ne)
    names = np.array(d["element_names"] + [""], dtype=str)
    rank = np.vectorize(_MAP_RANK.__getitem__, otypes=[np.int64])(per) if per.size else np.zeros(per.shape, np.int64)
    which = np.where(rank.max(axis=2) >= 0, rank.argmax(axis=2), ne)
    common = (d["parameter"], d["p"], d["omega"], d["stable_count"], worst, d["element_names"], per, names[which])
    if spur:
        return DesignMap(*common, np.array(d["best"], dtype=str).reshape(r, c), d["max_peak_to_peak"],
                         d["stable_period2"], bnd)
    return DesignMap(*common, None, None, None, bnd)


# the library's order of regimes (worst last); spur and element regimes, `none` below all
_MAP_RANK = {"none": -1, "no_impact": 0, "no_contact_loss": 0, "single_sided": 1, "double_sided": 2,
             "no_contact": 3}


@dataclass(frozen=True)
class Config:
    """A validated TOML config: its ``model`` (``SpurPair`` or ``GeneralModel``),
    solver ``harmonics`` and ``nu``, and ``studies`` (dicts in the config's layout)."""

    path: str
    model: Model
    harmonics: int
    nu: int
    studies: List[Dict[str, Any]]


def load_config(path: PathLike) -> Config:
    """Read and validate a config file as ``spurgear run`` does (``InputError`` naming the field)."""
    d = _spurgear.load_config_raw(os.fspath(path))
    return Config(os.fspath(path), d["model"], d["harmonics"], d["nu"], json.loads(d["studies_json"]))


# The child process of `run_config`: runs the config, writes the outcome as JSON to argv[2].
_RUN_CHILD = """
import json, sys
from spurgear import _spurgear as s
path, out, quiet, resume = json.loads(sys.argv[1])
try:
    res = {"ok": s.run_config_raw(path, out, quiet, resume)}
except KeyboardInterrupt:
    sys.exit(130)
except s.SolverError as e:
    res = {"error": type(e).__name__, "message": str(e)}
except s.InputError as e:
    res = {"error": "InputError", "message": str(e), "field": getattr(e, "field", None)}
sys.stdout.flush()
with open(sys.argv[2], "w") as fh:
    json.dump(res, fh)
"""


def _run_config_child(path: str, out: str, quiet: bool, resume: bool) -> bool:
    import subprocess
    import sys
    import tempfile

    pkg_parent = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([pkg_parent] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    with tempfile.TemporaryDirectory(prefix="spurgear-run-") as tmp:
        result = os.path.join(tmp, "result.json")
        args = json.dumps([path, out, quiet, resume])
        proc = subprocess.Popen([sys.executable, "-c", _RUN_CHILD, args, result], env=env)
        try:
            proc.wait()
        except BaseException:
            # Ctrl-C (or any other interruption): stop the run now
            proc.kill()
            proc.wait()
            raise
        if not os.path.exists(result):
            raise SolverError(f"run_config: the run process ended without a result (exit status {proc.returncode})")
        with open(result) as fh:
            res = json.load(fh)
    if "ok" in res:
        return bool(res["ok"])
    if res["error"] == "InputError":
        bad = InputError(res["message"])
        bad.field = res["field"]
        raise bad
    raise (ConvergenceError if res["error"] == "ConvergenceError" else SolverError)(res["message"])


def run_config(path: PathLike, out: PathLike, quiet: bool = True, resume: bool = False,
               in_process: bool = False) -> bool:
    """Run every study of a config into directory ``out`` (report.md, CSV, JSON, SVG),
    as ``spurgear run PATH --out OUT``. Returns ``True`` when every validation bound holds.

    The config and ``out`` are checked here first (``InputError`` naming the
    field). The studies then run in a child Python process (the library's
    studies do not poll for Ctrl-C), so Ctrl-C (``KeyboardInterrupt``) stops
    the run at once, for every model kind; the long studies keep checkpoints,
    and ``resume=True`` continues an interrupted run with the same data files
    as an uninterrupted one. ``in_process=True`` (or an interpreter without
    ``sys.executable``) runs in this process instead: Ctrl-C then raises at
    once, but the run finishes in the background.
    """
    p, o = os.fspath(path), os.fspath(out)
    _spurgear.check_run_config_raw(p, o)
    import sys

    if in_process or not sys.executable:
        return _spurgear.run_config_raw(p, o, bool(quiet), bool(resume))
    return _run_config_child(p, o, bool(quiet), bool(resume))
