"""Long calls release the GIL, and Ctrl-C (SIGINT) interrupts them within about a second."""

import os
import signal
import threading
import time

import pytest

import spurgear


def test_gil_released_during_frc():
    done = threading.Event()
    result = {}

    def work():
        result["curve"] = spurgear.frc(spurgear.SpurPair(), 0.2, 2.0, harmonics=64)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    # the main thread kept running Python code while the worker thread was inside Rust
    assert ticks > 50
    assert len(result["curve"]) > 100


def _interrupt_after(seconds):
    timer = threading.Timer(seconds, os.kill, args=(os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.mark.parametrize(
    "call",
    [
        lambda: spurgear.frc(spurgear.SpurPair(), 0.2, 2.0, harmonics=200),
        lambda: spurgear.simulate(spurgear.SpurPair(), 1.0, periods=100_000, samples_per_period=1),
        # the chaos set at 1.1 never settles: only Ctrl-C ends it early
        lambda: spurgear.steady_state(spurgear.SpurPair(mu=0.5, f0=0.1, ste=[0.2]), 1.1, periods=100_000),
    ],
    ids=["frc", "simulate", "steady_state"],
)
def test_ctrl_c_interrupts(call):
    _check_interrupt(call, stop_within=1.5)


IDLER = dict(inertia=[2e-3, 1e-3, 4e-3], base_radius=[0.04, 0.03, 0.06], mesh_stiffness=[2e8, 1.5e8],
             stiffness_variation=[4e7, 3e7], mesh_phase=1.2, mesh_damping=[300.0, 250.0], input_torque=30.0,
             backlash=[2e-5, 2e-5])


def _check_interrupt(call, stop_within):
    """Ctrl-C after 0.5 s raises KeyboardInterrupt within a second, and the
    computation itself stops (no worker thread left) within `stop_within` s."""
    assert spurgear._spurgear._active_jobs() == 0
    start = time.monotonic()
    timer = _interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        call()
    elapsed = time.monotonic() - start
    timer.join()
    assert elapsed < 1.5, f"took {elapsed:.2f} s to interrupt"
    while spurgear._spurgear._active_jobs() and time.monotonic() - start < 0.5 + stop_within:
        time.sleep(0.01)
    left = spurgear._spurgear._active_jobs()
    assert left == 0, f"{left} worker(s) still computing {time.monotonic() - start - 0.5:.2f} s after Ctrl-C"
    # the interpreter is usable afterwards
    assert spurgear.solve(spurgear.SpurPair(), 1.0).stable


@pytest.mark.parametrize(
    "call",
    [
        lambda m: spurgear.frc(m, 0.2, 2.5, harmonics=64),
        # N = 256: about 2 s uninterrupted on a quiet machine (N = 128 had become 0.4 s, inside the 0.5 s)
        lambda m: spurgear.param(m, "mesh2.phase1", 0.8, 0.0, 6.0, harmonics=256),
        lambda m: spurgear.simulate(m, 0.8, periods=100_000, samples_per_period=1),
        lambda m: spurgear.steady_state(m, 0.7, periods=100_000),
        lambda m: spurgear.shoot(m, 0.7),
        lambda m: spurgear.sweep(m, 0.3, 1.2, 400),
    ],
    ids=["frc", "param", "simulate", "steady_state", "shoot", "sweep"],
)
def test_ctrl_c_stops_generic_model_calls(call):
    _check_interrupt(lambda: call(spurgear.Idler(**IDLER)), stop_within=1.5)


def test_ctrl_c_stops_a_map_after_its_running_rows():
    # a map stops before its next row: the rows already running finish first
    m = spurgear.Idler(**IDLER)
    _check_interrupt(lambda: spurgear.map(m, "mesh2.phase1", 0.0, 3.0, 200, 0.3, 1.2, 6), stop_within=6.0)


def _children():
    """Live child processes of this process (Linux /proc)."""
    me, out = os.getpid(), []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    stat = fh.read()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == me and fields[0] != "Z":
                out.append(int(d))
    return out


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_ctrl_c_stops_run_config_of_a_generic_model(tmp_path):
    cfg = tmp_path / "long.toml"
    cfg.write_text(
        "[model.idler]\n" + "".join(f"{k} = {v!r}\n" for k, v in IDLER.items())
        + '[solver]\nharmonics = 64\n[[study]]\nkind = "frc"\nname = "long"\nfrom = 0.2\nto = 2.5\nsweep_points = 400\n'
    )
    _check_interrupt(lambda: spurgear.run_config(cfg, tmp_path / "out"), stop_within=1.5)
    assert _children() == []
    assert not (tmp_path / "out" / "report.md").exists()
