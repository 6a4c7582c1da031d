"""Takes stopped by a signal (issue 24, items 2 and 11): SIGTERM and SIGHUP clean up as Ctrl-C
does (every process the take started ends, its work folder goes, the exit status is 128 + the
signal's number); after SIGKILL, which nothing can catch, the processes end by themselves (the
sclang watches the process that started it, as the sidecar does) and the next run removes the
work folder the killed one left."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest
from commands import BREATHER

from breather.offline import takes

PASSAGE = Path(__file__).parents[2] / "examples" / "passage.txt"
# How long every process of a take has to end once its `breather` is stopped: the sclang's
# watch looks at its parent twice a second, the sidecar's too, and a stop waits a few seconds
# for the sclang before it kills it.
GONE_WITHIN = 15
WORK_FOLDERS = f"{takes.WORK_PREFIX}*"

pytestmark = [pytest.mark.sclang, pytest.mark.tts]


class Take:
    """A `breather` command run as a job system runs it, with every process it starts followed:
    those below it, and those started later by one of them (the sclang may start a sidecar)."""

    def __init__(self, *args: str, quiet: bool = True):
        self.proc = subprocess.Popen([BREATHER, *args, *(["--quiet"] if quiet else [])], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.seen: dict[int, psutil.Process] = {}

    def follow(self) -> None:
        """Add the processes below those seen (and below the command) to those seen."""
        roots = [psutil.Process(self.proc.pid)] if self.proc.poll() is None else []
        for process in roots + list(self.seen.values()):
            try:
                for child in process.children(recursive=True):
                    self.seen.setdefault(child.pid, child)
            except psutil.NoSuchProcess:
                continue

    def names(self) -> list[str]:
        alive = []
        for process in self.seen.values():
            try:
                if process.is_running() and process.status() != psutil.STATUS_ZOMBIE:
                    alive.append(process.name())
            except psutil.NoSuchProcess:
                continue
        return alive

    def wait_for(self, name: str, limit: float = 120) -> None:
        """Until a process of `name` (scsynth: the render is under way) runs below the command."""
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"it ended first: {self.proc.communicate()}"
            self.follow()
            if name in self.names():
                return
            time.sleep(0.1)
        raise AssertionError(f"no {name} within {limit} s: {self.names()}")

    def stop(self, sig: int) -> tuple[int, str]:
        """Send `sig` to the command alone; its exit status and its error output."""
        self.follow()
        os.kill(self.proc.pid, sig)
        try:
            _, err = self.proc.communicate(timeout=GONE_WITHIN)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
            raise AssertionError(f"{signal.Signals(sig).name} did not end it within {GONE_WITHIN} s") from None
        return self.proc.returncode, err

    def left_running(self) -> list[str]:
        """The names of the processes still running GONE_WITHIN s from now (any that goes sooner
        ends the wait); those still followed meanwhile."""
        deadline = time.monotonic() + GONE_WITHIN
        while time.monotonic() < deadline:
            self.follow()
            if not self.names():
                return []
            time.sleep(0.2)
        return self.names()

    def kill_all(self) -> None:
        for process in self.seen.values():
            try:
                process.kill()
            except psutil.NoSuchProcess:
                continue


def owner_pid(work: Path) -> int | None:
    """The pid of the process that made the work folder `work` (None while it is being made)."""
    try:
        return int(json.loads((work / takes.OWNER_FILE).read_text())["pid"])
    except (OSError, ValueError, KeyError):
        return None


def long_text(tmp_path: Path, name: str = "long") -> Path:
    path = tmp_path / f"{name}.txt"
    path.write_text(PASSAGE.read_text() * 6)
    return path


def stopped_render(tmp_path: Path, sig: int, *args: str) -> tuple[Take, int, str]:
    take = Take("render", str(long_text(tmp_path)), "--out", str(tmp_path / "out"), "--no-plot", *args)
    try:
        take.wait_for("scsynth")
        code, err = take.stop(sig)
    except BaseException:
        take.kill_all()
        raise
    return take, code, err


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_render_stopped_by_a_signal_leaves_nothing(tmp_path, sig):
    take, code, err = stopped_render(tmp_path, sig)
    try:
        left = take.left_running()
    finally:
        take.kill_all()
    assert left == [], f"{signal.Signals(sig).name} left these running: {left}"
    assert code == 128 + sig, err
    assert err.strip().endswith(f"stopped by {signal.Signals(sig).name}"), err
    assert list((tmp_path / "out").glob(WORK_FOLDERS)) == [], "its work folder is gone"


def test_a_killed_render_leaves_no_process_and_the_next_run_removes_its_work_folder(tmp_path):
    take, code, _ = stopped_render(tmp_path, signal.SIGKILL)
    try:
        left = take.left_running()
    finally:
        take.kill_all()
    assert code == -signal.SIGKILL
    assert left == [], f"SIGKILL left these running: {left}"
    out = tmp_path / "out"
    assert len(list(out.glob(WORK_FOLDERS))) == 1, "nothing could remove it"
    short = tmp_path / "short.txt"
    short.write_text("A short one.")
    result = subprocess.run([BREATHER, "render", str(short), "--out", str(out), "--no-plot", "--quiet"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert list(out.glob(WORK_FOLDERS)) == [], "the next run removed the one its killed owner left"
    assert (out / "short.wav").is_file()


def assert_sigterm_leaves_nothing(take: Take, out: Path) -> None:
    """Once `take` renders (its scsynth runs), SIGTERM ends it with 128 + 15 and leaves no process
    and no work folder in `out`."""
    try:
        take.wait_for("scsynth")
        code, err = take.stop(signal.SIGTERM)
        left = take.left_running()
    finally:
        take.kill_all()
    assert left == [], f"SIGTERM left these running: {left}"
    assert code == 128 + signal.SIGTERM, err
    assert list(out.glob(WORK_FOLDERS)) == []


def test_a_dialogue_stopped_by_sigterm_leaves_nothing(tmp_path):
    script = tmp_path / "scene.txt"
    script.write_text("".join(f"{'ADA' if i % 2 else 'BEN'}: {line}\n"
                              for i, line in enumerate(PASSAGE.read_text().split(". ") * 3) if line.strip()))
    assert_sigterm_leaves_nothing(Take("render", "--dialogue", str(script), "--out", str(tmp_path / "out"),
                                       "--no-plot"), tmp_path / "out")


def test_a_batch_stopped_by_sigterm_stops_every_session(tmp_path):
    lines = tmp_path / "lines.csv"
    text = PASSAGE.read_text().replace('"', "'").replace("\n", " ")
    lines.write_text("id,text,seed\n" + "".join(f'line{i},"{text}",{i}\n' for i in range(6)))
    assert_sigterm_leaves_nothing(Take("batch", str(lines), "--out", str(tmp_path / "out"), "--workers", "2",
                                       "--no-plot"), tmp_path / "out")


def test_a_killed_batch_leaves_the_takes_it_finished_to_the_next_run(tmp_path):
    lines = tmp_path / "lines.csv"
    long = PASSAGE.read_text().replace('"', "'").replace("\n", " ") * 10  # still rendering when the batch is killed
    lines.write_text(f'id,text\na,"A short one."\nb,"Another short one."\nc,"{long}"\n')
    out = tmp_path / "out"
    take = Take("batch", str(lines), "--out", str(out), "--no-plot")
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob(f"{WORK_FOLDERS}/take-1/info.tsv")) and time.monotonic() < deadline:
            time.sleep(0.05)
        code, _ = take.stop(signal.SIGKILL)
        left = take.left_running()
    finally:
        take.kill_all()
    assert code == -signal.SIGKILL and left == [], left
    assert not (out / "a.wav").exists(), "a session's takes are moved into place at its end"
    again = Take("batch", str(lines), "--out", str(out), "--no-plot")
    jobs: list[list[str]] = []
    try:
        while again.proc.poll() is None and not jobs:  # its session's texts
            jobs = [p.read_text().splitlines() for p in out.glob(f"{WORK_FOLDERS}/jobs.tsv")
                    if owner_pid(p.parent) == again.proc.pid]
            time.sleep(0.05)
        output, err = again.proc.communicate(timeout=300)
    finally:
        again.kill_all()
    assert again.proc.returncode == 0, err
    assert [len(j) for j in jobs] == [1], f"only the line it had not finished is rendered: {jobs}"
    assert "3 lines: 3 rendered" in output
    assert all((out / f"{i}.wav").is_file() for i in "abc")
    assert list(out.glob(WORK_FOLDERS)) == []


@pytest.mark.realtime
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_a_demo_stopped_by_a_signal_quits_its_server(tmp_path, sig):
    take = Take("demo", "--text-file", str(long_text(tmp_path)), "--out", str(tmp_path / "out"), quiet=False)
    try:
        take.wait_for("scsynth")
        time.sleep(3)  # the character has started, its sidecar too
        code, err = take.stop(sig)
        left = take.left_running()
    finally:
        take.kill_all()
    assert left == [], f"{signal.Signals(sig).name} left these running: {left}"
    assert code == (128 + sig if sig != signal.SIGKILL else -sig), err
    if sig != signal.SIGKILL:
        assert list((tmp_path / "out").glob(WORK_FOLDERS)) == []
