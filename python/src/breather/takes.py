"""Takes from the shell: an offline render (NRT) or the real-time demo, run through sclang.

Both run a script from ``sc/scripts`` headless (``QT_QPA_PLATFORM=offscreen``, a language
configuration made for the run, so nothing is installed into the user's SuperCollider),
inside ``timeout``, in a work folder inside the output folder. Only when everything worked
are the four files moved into place: a failed run leaves no partial files.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Iterator

import soundfile

from breather import report

SC_DIR = Path(os.environ.get("BREATHER_SC_DIR", Path(__file__).resolve().parents[3] / "sc"))


class TakeError(Exception):
    """A take could not be made; ``status`` is the exit status to give (2: bad input)."""

    def __init__(self, message: str, status: int = 1):
        super().__init__(message)
        self.status = status


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sclang_command(script: Path, work: Path) -> list[str]:
    """sclang on a script, with a language configuration (in `work`) holding only sc/."""
    config = work / "sclang_conf.yaml"
    config.write_text(f"includePaths:\n    - {SC_DIR}\nexcludePaths: []\npostInlineWarnings: false\n")
    return ["sclang", "-l", str(config), str(script)]


def sclang_env(extra: dict[str, str]) -> dict[str, str]:
    """The environment of a headless sclang (Qt offscreen; no sandbox when root)."""
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", **extra}
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        env["QTWEBENGINE_DISABLE_SANDBOX"] = "1"
    return env


def run_sclang(script: str, env: dict[str, str], work: Path, limit: float) -> str:
    if shutil.which("sclang") is None:
        raise TakeError("sclang is not installed (make setup installs supercollider-language)")
    command = ["timeout", "--kill-after=5", str(int(limit)), *sclang_command(SC_DIR / "scripts" / script, work)]
    full_env = sclang_env({"BREATHER_WORK": str(work), **env})
    try:
        result = subprocess.run(command, env=full_env, stdin=subprocess.DEVNULL,
                                capture_output=True, text=True, errors="replace")
    except OSError as error:
        raise TakeError(f"could not run sclang: {error}") from None
    output = result.stdout + result.stderr
    failed = re.search(r"BREATHER-ERROR (.*)", output)
    if failed:
        raise TakeError(failed.group(1).strip(), 2 if result.returncode == 2 else 1)
    if result.returncode == 124:
        raise TakeError(f"sclang did not finish within {int(limit)} s")
    if "Library has not been compiled successfully" in output:
        raise TakeError("the Breather class library did not compile")
    if result.returncode != 0:
        raise TakeError(f"sclang failed (status {result.returncode}): {output.strip().splitlines()[-1:] or ''}")
    return output


def check_output_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".breather-check-"):
            pass
    except OSError as error:
        raise TakeError(f"cannot write to {out}: {error.strerror or error}", 2) from None


def _move_into_place(out: Path, paths: list[Path]) -> list[Path]:
    placed = []
    for path in paths:
        target = out / path.name
        os.replace(path, target)
        placed.append(target)
    return placed


def render(texts: list[tuple[str, str]], out: Path, preset: str, settings: list[tuple[str, float]],
           stems: bool = False, sidecar_port: int | None = None) -> list[Path]:
    """Render each (name, text) offline into out/NAME.wav, -frames.csv, -breaths.json and .png,
    all in one sclang session. Nothing is moved into `out` unless every take worked."""
    names = [name for name, _ in texts]
    if len(set(names)) != len(names):
        raise TakeError(f"two texts would make takes of one name: {sorted(n for n in names if names.count(n) > 1)[0]}", 2)
    check_output_dir(out)
    work = Path(tempfile.mkdtemp(dir=out, prefix=".breather-render-"))
    try:
        port = sidecar_port or free_port()
        jobs = []
        for i, (name, text) in enumerate(texts):
            folder = work / f"take-{i}"
            folder.mkdir()
            (folder / "source.txt").write_bytes(text.encode("utf-8"))
            jobs.append(f"{folder / 'source.txt'}\t{folder}\n")
        (work / "jobs.tsv").write_text("".join(jobs))
        env = {"BREATHER_JOBS": str(work / "jobs.tsv"), "BREATHER_PRESET": preset,
               "BREATHER_SET": ";".join(f"{k}={v!r}" for k, v in settings),
               "BREATHER_SIDECAR_PORT": str(port), "BREATHER_STEMS": "1" if stems else "0"}
        # While sclang runs: the sidecar starts (the two take about as long), and the
        # plotting library loads (it takes as long as the plot).
        threading.Thread(target=report.load_plotting, daemon=True).start()
        with _sidecar(port):
            run_sclang("render.scd", env, work, limit=600 + sum(len(t) for _, t in texts) / 20)
        finished = [_finish(work / f"take-{i}", name, stems, text) for i, (name, text) in enumerate(texts)]
        return _move_into_place(out, [path for paths in finished for path in paths])
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _finish(work: Path, name: str, stems: bool, text: str) -> list[Path]:
    """The four files (and the stems) of the take BreatherRender wrote into `work`, beside it."""
    take = report.take_from_render(name, text, work, stems)
    files = report.write_take(work, take, sound=None if stems else work / "take.wav")
    if stems:
        os.replace(work / "stems.wav", work / f"{name}-stems.wav")
        files.append(work / f"{name}-stems.wav")
    return files


def finish_render(work: Path, name: str, out: Path, stems: bool = False) -> list[Path]:
    """The four files of a take that BreatherRender (Breather.render in sclang) wrote into `work`."""
    if not name or "/" in name or name.startswith("."):
        raise TakeError(f"{name!r} is not a take name", 2)
    try:
        text = (work / "text.txt").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise TakeError(f"{work} holds no render: {error}", 2) from None
    check_output_dir(out)
    try:
        return _move_into_place(out, _finish(work, name, stems, text))
    except (OSError, RuntimeError, ValueError) as error:
        raise TakeError(f"{work} holds no complete render: {error}", 2) from None


@contextlib.contextmanager
def _sidecar(port: int) -> Iterator[None]:
    """A sidecar of this run's own, stopped by its handle afterwards."""
    proc = subprocess.Popen([sys.executable, "-m", "breather", "serve", "--port", str(port),
                             "--parent-pid", str(os.getpid())],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        yield
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def demo(text: str, out: Path, name: str = "demo") -> list[Path]:
    """Play `text` in real time through JACK and record the take into out/demo.*."""
    check_output_dir(out)
    work = Path(tempfile.mkdtemp(dir=out, prefix=f".{name}-demo-"))
    try:
        env = {"BREATHER_TEXT_FILE": str(work / "text.txt"), "BREATHER_SERVER_PORT": str(free_port()),
               "BREATHER_SIDECAR_PORT": str(free_port())}
        (work / "text.txt").write_bytes(text.encode("utf-8"))
        output = run_sclang("demo.scd", env, work, limit=120 + len(text) * 0.3)
        audio, rate = soundfile.read(str(work / "demo.wav"), dtype="float32", always_2d=True)
        frames_text = (work / "demo-frames.csv").read_text()
        take = report.Take(name, audio, rate, report.read_frames_csv(work / "demo-frames.csv"),
                           report.breaths(text, report.read_timeline(work / "timeline.tsv")))
        (work / "demo-frames.csv").unlink()
        (work / "demo.wav").unlink()
        files = report.write_take(work, take, frames_text)
        summary = re.search(r"DEMO-OK (.*)", output)
        if summary:
            print(f"breather: {summary.group(1)}")
        return _move_into_place(out, files)
    finally:
        shutil.rmtree(work, ignore_errors=True)
