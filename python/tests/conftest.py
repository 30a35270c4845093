"""Shared fixtures: the repository root and the `spurgear` CLI binary, if built."""

import json
import pathlib
import signal
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

# Python leaves SIGINT ignored when it starts with it ignored (a job started
# with `&` from a non-interactive shell, or under `nohup`): the Ctrl-C tests
# would then never see a KeyboardInterrupt. They test the package, not the
# launcher, so the interpreter's own handler is put back.
signal.signal(signal.SIGINT, signal.default_int_handler)


def cli_binary():
    """The built `spurgear` binary (release first, then the test build), or None."""
    for profile in ("release", "debug"):
        exe = ROOT / "target" / profile / "spurgear"
        if exe.is_file():
            return exe
    return None


@pytest.fixture(scope="session")
def cli():
    """Run the CLI with `--json` and parse its output; skips when it is not built."""
    exe = cli_binary()
    if exe is None:
        pytest.skip("no target/release/spurgear or target/debug/spurgear: build it with "
                    "`cargo build --release -p validate --bin spurgear` to compare with the CLI")

    def run(*args):
        out = subprocess.run([str(exe), *args, "--json"], check=True, capture_output=True, text=True)
        return json.loads(out.stdout)

    return run


@pytest.fixture(scope="session")
def root():
    return ROOT
