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
    ],
    ids=["frc", "simulate"],
)
def test_ctrl_c_interrupts(call):
    start = time.monotonic()
    timer = _interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        call()
    elapsed = time.monotonic() - start
    timer.join()
    assert elapsed < 1.5, f"took {elapsed:.2f} s to interrupt"
    # the interpreter is usable afterwards
    assert spurgear.solve(spurgear.SpurPair(), 1.0).stable
