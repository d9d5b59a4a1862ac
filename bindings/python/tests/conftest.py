"""Fixtures: a private iceoryx2 root and prefix per test, and a real tendond
on it (from $TENDON_BIN_DIR, default the repository's target/debug)."""

import glob
import itertools
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "bindings" / "python" / "examples"
RECORDING = REPO / "bindings" / "data" / "session-1khz.csv"
_count = itertools.count()


def bin_dir() -> Path:
    return Path(os.environ.get("TENDON_BIN_DIR", REPO / "target" / "debug"))


def program(name: str) -> Path:
    path = bin_dir() / name
    if not path.is_file():
        pytest.fail(f"{path} not found: cargo build -p service -p tendon-replay, or set TENDON_BIN_DIR")
    return path


class Sandbox:
    """An iceoryx2 root folder and file prefix of this test alone, set in
    this process's environment (DeviceLink reads it as tendond does)."""

    def __init__(self, tag: str):
        n = next(_count)
        ident = f"{os.getpid():x}x{n:x}"
        # Short: iceoryx2 puts unix sockets in the root, at most 107 bytes a path.
        self.root = Path(f"/tmp/tdpy-{tag[:8]}-{ident}")
        self.prefix = f"iox2_py{ident}_"
        self.instance = f"py{ident}"
        self.children = []

    def env(self) -> dict:
        return dict(os.environ, TENDON_IOX2_ROOT=str(self.root), TENDON_IOX2_PREFIX=self.prefix)

    def start_tendond(self, instance=None, log=None) -> subprocess.Popen:
        """tendond as tendon-replay starts it, on this sandbox."""
        instance = instance or self.instance
        out = open(log, "w") if log else subprocess.DEVNULL
        child = subprocess.Popen(
            [str(program("tendond")), "--instance", instance, "--no-realtime", "--cpu", "-1"],
            env=self.env(),
            stdout=out,
            stderr=subprocess.STDOUT if log else subprocess.DEVNULL,
        )
        self.children.append(child)
        return child

    def run(self, args, timeout_s=300.0) -> subprocess.CompletedProcess:
        return subprocess.run(args, env=self.env(), capture_output=True, text=True, timeout=timeout_s)

    def stop(self, child: subprocess.Popen, sig=signal.SIGTERM) -> None:
        if child.poll() is None:
            child.send_signal(sig)
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()

    def clean(self) -> None:
        for child in self.children:
            self.stop(child)
        for path in glob.glob(f"/dev/shm/{self.prefix}*"):
            try:
                os.remove(path)
            except OSError:
                pass
        shutil.rmtree(self.root, ignore_errors=True)


@pytest.fixture
def sandbox(request, monkeypatch):
    box = Sandbox(request.node.name.replace("test_", ""))
    monkeypatch.setenv("TENDON_IOX2_ROOT", str(box.root))
    monkeypatch.setenv("TENDON_IOX2_PREFIX", box.prefix)
    yield box
    box.clean()


def wait_for(predicate, timeout_s: float, what: str) -> None:
    give_up = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > give_up:
            pytest.fail(f"no {what} after {timeout_s} s")
        time.sleep(0.02)
