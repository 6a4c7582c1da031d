"""Shared fixtures: a real ``breather serve`` process on a free port, stopped by its handle; the
command line run in this process (`cli`)."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from commands import BREATHER

from breather.cli import main

HERE = Path(__file__).parent


class Sidecar:
    """``breather serve`` with its cache (and inbox) in ``cache`` and its log beside it."""

    proc: subprocess.Popen[str]  # set by start

    def __init__(self, cache: Path, *extra: str, env: dict[str, str] | None = None):
        self.cache = cache
        self.log = cache.parent / "sidecar.log"
        self.args = [BREATHER, "serve", "--port", "0", "--cache", str(cache), "--log-file", str(self.log), *extra]
        # The fakes' folder first; a caller's PYTHONPATH kept (a work tree that shares another's venv).
        path = os.pathsep.join(p for p in (str(HERE), os.environ.get("PYTHONPATH", "")) if p)
        self.env = {**os.environ, "PYTHONPATH": path, **(env or {})}
        self.running = False
        self.port = 0

    def start(self, pass_fds: tuple[int, ...] = ()) -> Sidecar:
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=self.env, text=True,
                                     pass_fds=pass_fds)
        self.running = True
        assert self.proc.stdout is not None and self.proc.stderr is not None
        line = self.proc.stdout.readline()
        match = re.search(r"serving on 127\.0\.0\.1:(\d+)", line)
        if not match:
            self.proc.kill()
            raise RuntimeError(f"breather serve did not start: {line!r} {self.proc.stderr.read()}")
        self.port = int(match.group(1))
        return self

    def stop(self) -> int:
        if not self.running:
            return 0
        self.running = False
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            code = self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()
        return code


@pytest.fixture
def sidecar_factory(tmp_path):
    started: list[Sidecar] = []

    def make(*extra: str, cache: Path | None = None, env: dict[str, str] | None = None,
             pass_fds: tuple[int, ...] = ()) -> Sidecar:
        car = Sidecar(cache or tmp_path / "cache", *extra, env=env).start(pass_fds)
        started.append(car)
        return car

    yield make
    for car in started:
        car.stop()


@pytest.fixture
def cli(capsys, monkeypatch):
    """``breather ARGS`` run in this process (``breather.cli.main``), for tests of what the command
    does rather than of its process: its status and output as ``subprocess.run`` gives them, as
    text; `stdin` is what it reads from standard input."""

    def run(*args: str, stdin: bytes = b"") -> subprocess.CompletedProcess[str]:
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin), encoding="utf-8"))
        capsys.readouterr()
        try:
            code = main(list(args))
        except SystemExit as stop:  # argparse's --help and --version
            code = stop.code if isinstance(stop.code, int) else int(stop.code is not None)
        printed = capsys.readouterr()
        return subprocess.CompletedProcess([BREATHER, *args], code, printed.out, printed.err)

    return run


@pytest.fixture(scope="session")
def facts() -> dict:
    """What the class library says of the facts it shares with the package (tests/e2e/facts.scd),
    as sclang prints them; tests that need a constant of the planner read it here. Needs sclang."""
    from sclang import ROOT, run_script

    out = run_script(ROOT / "tests" / "e2e" / "facts.scd", {})
    lines = [line for line in out.splitlines() if line.startswith("FACTS ")]
    assert lines, f"sclang printed no facts:\n{out[-3000:]}"
    found: dict = json.loads(lines[0][len("FACTS "):])
    return found


@pytest.fixture(scope="session")
def mirrored():
    """One live take (sclang, scsynth on JACK, the sidecar), mirrored to a receiver here in each
    format: every message each got, with its arrival time and time tag. Needs JACK."""
    from sclang import MIRROR_CLIENTS, MIRROR_TEXT, mirror_take

    run = mirror_take(MIRROR_TEXT, clients=MIRROR_CLIENTS)
    assert "E2E DONE" in run.output, run.output[-3000:]
    return run
