"""Takes from the shell: an offline render (NRT) or the real-time demo, run through sclang.

Both run a script from the quark's ``scripts`` folder headless (``QT_QPA_PLATFORM=offscreen``, a language
configuration made for the run, so nothing is installed into the user's SuperCollider),
inside ``timeout``, in a work folder inside the output folder. Only when everything worked
are the four files moved into place: a failed run leaves no partial files.

The class library (the quark folder ``sc/Breather`` with ``classes`` and ``scripts``) is
found by ``find_sc_dir``: ``$BREATHER_SC_DIR``; else the checkout this package runs from (an
editable install); else where SuperCollider's Quarks put it (``downloaded-quarks/Breather``
in the user's SuperCollider folder, or a folder that ``sclang_conf.yaml`` includes, as
``Quarks.install`` of a checkout writes it, or ``Extensions/Breather``).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

import platformdirs
import psutil

from breather.offline import stopping
from breather.offline.plotting import PLOT_MISSING, can_plot
from breather.offline.progress import Progress
from breather.protocol import DEFAULT_SEED, DEFAULT_STYLE, MAX_SEED, check_style

# How many groups an offline render's sidecar renders ahead of the one asked for (service.py):
# none. espeak-ng's sound of an utterance depends, by a few samples, on what the same process
# said before it; with renders ahead on several TTS workers which worker says what depends on
# timing, and a render with a cold cache would no longer be the same, byte for byte, as another.
# Asked one after another, the groups go to one TTS worker, in a fixed order: a second would
# only sit idle (about 25 MiB of the render's peak). TTS is not what an offline render waits
# for: 2 s of espeak-ng for 20 minutes of speech.
PREFETCH_GROUPS = 0
RENDER_TTS_WORKERS = 1

# What sclang prints once it has compiled its class library. While it compiles, sclang holds
# about 100 MiB more than it does after (Debian's Qt sclang: 200-220 MiB for half a second,
# then 120), so a render's sidecar starts its TTS workers only when this line comes.
_COMPILED = "compile done"

# Qt's WebEngine, which sclang loads at start-up, starts two helper processes (about 90 MiB)
# that a headless take never uses; in a single process it starts none.
_HEADLESS_WEBENGINE = "--single-process"


# The class-library overwrites of an offline take's sclang: it builds none of the SynthDefs that
# only a booted server uses (the folder's .sc file says which). They sit below a folder named
# `ignore`, which sclang never enters on its own: a quark installed from a clone of the whole
# repository leaves them out; an offline take's configuration names this folder outright.
OFFLINE_START_UP = Path(__file__).resolve().parent / "offline_sclang" / "ignore" / "SystemOverwrites"

# The file that marks a folder as Breather's class library: the quark's own.
_LIBRARY_MARK = Path("Breather.quark")

# A take's work folder in its output folder: ".breather-KIND-" and a random part. It holds
# OWNER_FILE, which names the process that made it (host, pid and start time): a run killed
# (SIGKILL) cannot remove its own, and a later run in the same folder removes every one whose
# process is gone. One without the file (a run killed as it made it, or of an older version)
# is removed once it is OWNERLESS_AGE seconds old.
WORK_PREFIX = ".breather-"
WORK_KINDS = ("render", "dialogue", "demo")
OWNER_FILE = "owner"
OWNERLESS_AGE = 60.0
# A take of a render's work folder (take-N): TAG_FILE holds the tag its caller gave it (batch:
# its line's hash), by which a later run may use it (finished_takes) once the render has
# written its INFO_FILE, BreatherRender's last (its infoFile).
TAG_FILE = "tag"
INFO_FILE = "info.tsv"
_SOURCE_FILE = "source.txt"  # the text of a render's take, in its take folder


class TakeError(Exception):
    """A take could not be made; ``status`` is the exit status to give (2: bad input)."""

    def __init__(self, message: str, status: int = 1):
        super().__init__(message)
        self.status = status


def sc_dir_candidates(environ: Mapping[str, str] | None = None) -> list[Path]:
    """Where the class library may be, in the order ``find_sc_dir`` tries (not $BREATHER_SC_DIR)."""
    environ = os.environ if environ is None else environ
    checkout = Path(__file__).resolve().parents[4] / "sc" / "Breather"  # python/src/breather/offline/takes.py
    # SuperCollider's user folder: ~/.local/share/SuperCollider on Linux, Application Support on
    # macOS, AppData\Local on Windows; sclang_conf.yaml is in it or in the config folder.
    data = Path(platformdirs.user_data_dir("SuperCollider", appauthor=False))
    config = Path(platformdirs.user_config_dir("SuperCollider", appauthor=False))
    found = [checkout, data / "downloaded-quarks" / "Breather" / "sc" / "Breather"]
    for conf in dict.fromkeys([config / "sclang_conf.yaml", data / "sclang_conf.yaml"]):
        for included in _include_paths(conf):
            found += [included, included / "sc" / "Breather"]
    found += [data / "Extensions" / "Breather", data / "Extensions" / "Breather" / "sc" / "Breather"]
    return found


def _include_paths(conf: Path) -> list[Path]:
    """The includePaths of an sclang_conf.yaml, as sclang writes it (one "- path" a line)."""
    try:
        lines = conf.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    paths, inside = [], False
    for line in lines:
        if line and not line[0].isspace():
            inside = line.startswith("includePaths:")
        elif inside and line.strip().startswith("- "):
            paths.append(Path(line.strip()[2:].strip().strip("'\"")).expanduser())
    return paths


def find_sc_dir(environ: Mapping[str, str] | None = None) -> Path:
    """The class library's folder (the quark ``sc/Breather``), or TakeError saying where to set it."""
    environ = os.environ if environ is None else environ
    given = environ.get("BREATHER_SC_DIR")
    if given:
        if not (Path(given) / _LIBRARY_MARK).is_file():
            raise TakeError(f"BREATHER_SC_DIR={given} holds no Breather class library ({_LIBRARY_MARK} is missing)")
        return Path(given)
    for folder in sc_dir_candidates(environ):
        if (folder / _LIBRARY_MARK).is_file():
            return folder
    raise TakeError("cannot find Breather's SuperCollider class library (installed as a quark, or a checkout); "
                    "set BREATHER_SC_DIR to its sc/Breather folder")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def sclang_command(script: Path, work: Path, offline: bool = False) -> list[str]:
    """sclang on a script, with a language configuration (in `work`) holding only sc/ and, for
    a script that only renders NRT (`offline`), OFFLINE_START_UP."""
    config = work / "sclang_conf.yaml"
    paths = "".join(f"    - {path}\n" for path in [find_sc_dir(), *([OFFLINE_START_UP] if offline else [])])
    config.write_text(f"includePaths:\n{paths}excludePaths: []\npostInlineWarnings: false\n")
    return ["sclang", "-l", str(config), str(script)]


def sclang_env(extra: dict[str, str]) -> dict[str, str]:
    """The environment of a headless sclang (Qt offscreen; no sandbox when root)."""
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "QTWEBENGINE_CHROMIUM_FLAGS": _HEADLESS_WEBENGINE, **extra}
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        env["QTWEBENGINE_DISABLE_SANDBOX"] = "1"
    return env


def run_sclang(script: str, env: dict[str, str], work: Path, limit: float, progress: Progress | None = None,
               sizes: list[int] | None = None, on_phase: Callable[[int], None] | None = None,
               on_compiled: Callable[[], None] | None = None, offline: bool = False) -> str:
    """Run a script of the quark's ``scripts`` folder; its output (stdout and stderr together).
    Its lines ``BREATHER-PROGRESS <job> <byte offset>`` (a group asked for, of the job-th text,
    whose byte sizes are `sizes`) move `progress`; ``BREATHER-PHASE <job> <words>`` (the job-th
    text's NRT render begins: it has all its groups) names the phase and calls `on_phase(job)`;
    `on_compiled` is called when sclang has compiled its class library. `offline`: the script
    only renders NRT (see sclang_command)."""
    if shutil.which("sclang") is None:
        raise TakeError("sclang is not installed (make setup installs supercollider-language)")
    language = sclang_command(find_sc_dir() / "scripts" / script, work, offline)
    command = ["timeout", "--kill-after=5", str(int(limit)), *language]
    stop_file = work / stopping.STOP_FILE
    full_env = sclang_env({"BREATHER_WORK": str(work), stopping.PARENT_PID_VARIABLE: str(os.getpid()),
                           stopping.STOP_FILE_VARIABLE: str(stop_file), **env})
    try:
        proc = subprocess.Popen(command, env=full_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, errors="replace")
    except OSError as error:
        raise TakeError(f"could not run sclang: {error}") from None
    before = [sum((sizes or [])[:i]) for i in range(len(sizes or []) + 1)]
    if progress is not None and sizes:
        progress.start(sum(sizes), "asking for breath groups")
    lines: list[str] = []
    with proc, stopping.session(proc, stop_file):
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if on_compiled is not None and line.startswith(_COMPILED):
                on_compiled()
            if not line.startswith("BREATHER-"):
                continue
            if line.startswith("BREATHER-PROGRESS ") and progress is not None:
                job, offset = (int(x) for x in line.split()[1:3])
                if job < len(before):
                    progress.update(before[job] + offset)
            elif line.startswith("BREATHER-PHASE "):
                _, job_text, words = (line.strip().split(" ", 2) + ["", ""])[:3]
                if progress is not None:
                    progress.phase(words)
                if on_phase is not None and job_text.isdigit():
                    on_phase(int(job_text))
        proc.wait()
    output = "".join(lines)
    # "BREATHER-ERROR <status> <message>": the script's own word, as sclang's exit status is
    # not always the one the script gave.
    failed = re.search(r"BREATHER-ERROR ([12]) (.*)", output)
    if failed:
        raise TakeError(failed.group(2).strip(), int(failed.group(1)))
    if proc.returncode == 124:
        raise TakeError(f"sclang did not finish within {int(limit)} s")
    if "Library has not been compiled successfully" in output:
        raise TakeError("the Breather class library did not compile")
    if proc.returncode != 0:
        raise TakeError(f"sclang failed (status {proc.returncode}): {output.strip().splitlines()[-1:] or ''}")
    return output


def check_output_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".breather-check-"):
            pass
    except OSError as error:
        raise TakeError(f"cannot write to {out}: {error.strerror or error}", 2) from None


def _owner() -> dict[str, object]:
    return {"host": socket.gethostname(), "pid": os.getpid(), "started": psutil.Process().create_time()}


def _owner_gone(folder: Path) -> bool:
    """Whether the process that made the work folder `folder` is gone (one of another host is not)."""
    try:
        owner = json.loads((folder / OWNER_FILE).read_text(encoding="utf-8"))
        host, pid, started = owner["host"], int(owner["pid"]), float(owner["started"])
    except (OSError, ValueError, KeyError, TypeError):
        try:
            return time.time() - folder.stat().st_mtime > OWNERLESS_AGE
        except OSError:
            return False  # gone meanwhile
    if host != socket.gethostname():
        return False
    try:
        return abs(psutil.Process(pid).create_time() - started) > 1  # another process has its pid now
    except psutil.Error:  # NoSuchProcess: gone; AccessDenied: alive
        return not psutil.pid_exists(pid)


def stale_work_folders(out: Path) -> list[Path]:
    """The work folders in `out` whose process is gone (see WORK_PREFIX)."""
    try:
        entries = list(out.iterdir())
    except OSError:
        return []
    kinds = tuple(f"{WORK_PREFIX}{kind}-" for kind in WORK_KINDS)
    return sorted(p for p in entries if p.name.startswith(kinds) and p.is_dir() and _owner_gone(p))


def remove_stale_work_folders(out: Path) -> None:
    for folder in stale_work_folders(out):
        shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def work_folder(out: Path, kind: str) -> Iterator[Path]:
    """A work folder of `kind` (WORK_KINDS) inside `out` (made if it is not there:
    check_output_dir), removed at the end with all it holds; those that killed runs left are
    removed first. When what runs inside fails, an `out` made here goes too if it is empty: a
    failed take leaves nothing behind, not even the folder it was to go in."""
    assert kind in WORK_KINDS
    made = not out.exists()
    check_output_dir(out)
    remove_stale_work_folders(out)
    work = Path(tempfile.mkdtemp(dir=out, prefix=f"{WORK_PREFIX}{kind}-"))
    failed = True
    try:
        (work / OWNER_FILE).write_text(json.dumps(_owner()), encoding="utf-8")
        yield work
        failed = False
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if failed and made:
            with contextlib.suppress(OSError):  # something else was put in it meanwhile
                out.rmdir()


def _move_into_place(out: Path, paths: list[Path]) -> list[Path]:
    placed = []
    for path in paths:
        target = out / path.name
        os.replace(path, target)
        placed.append(target)
    return placed


def settings_text(settings: list[tuple[str, float]]) -> str:
    """Parameter settings as the scripts read them (BreatherRender.paramsFrom): "name=value;name=value"."""
    return ";".join(f"{k}={v!r}" for k, v in settings)


def render(texts: list[tuple[str, str]], out: Path, preset: str, settings: list[tuple[str, float]],
           stems: bool = False, sidecar_port: int | None = None, style: str = DEFAULT_STYLE,
           seed: int = DEFAULT_SEED, breath_sounds: Path | None = None, plot: bool = True,
           progress: Progress | None = None, voice: str = "", tags: list[str] | None = None) -> list[Path]:
    """Render each (name, text) offline into out/NAME.wav, -frames.csv, -breaths.json and .png,
    all in one sclang session, the breath groups placed in `style`, the breaths varied by
    `seed`, played from the recordings in `breath_sounds`, spoken by `voice` ("" for the
    language's default; render.scd reads them from $BREATHER_STYLE, $BREATHER_SEED,
    $BREATHER_BREATH_SOUNDS, $BREATHER_VOICE). Nothing is moved into `out`
    unless every take worked. ``plot=False``: no NAME.png. `progress` hears of every breath
    group as the render asks for it, and of each take's files. `tags`, one a text, are kept
    with each take in the work folder, where a later run finds those a killed one finished
    (finished_takes)."""
    try:
        style = check_style(style)
    except ValueError as error:
        raise TakeError(str(error), 2) from None
    if not 0 <= seed <= MAX_SEED:
        raise TakeError(f"a seed is a whole number 0..{MAX_SEED}, not {seed}", 2)
    names = [name for name, _ in texts]
    if len(set(names)) != len(names):
        twice = sorted(n for n in names if names.count(n) > 1)[0]
        raise TakeError(f"two texts would make takes of one name: {twice}", 2)
    if plot:
        _check_plotting()
    find_sc_dir()
    with work_folder(out, "render") as work:
        port = sidecar_port or free_port()
        jobs = []
        for i, (_, text) in enumerate(texts):
            folder = work / f"take-{i}"
            folder.mkdir()
            (folder / _SOURCE_FILE).write_bytes(text.encode("utf-8"))
            if tags is not None:
                (folder / TAG_FILE).write_text(tags[i], encoding="utf-8")
            jobs.append(f"{folder / _SOURCE_FILE}\t{folder}\n")
        (work / "jobs.tsv").write_text("".join(jobs))
        env = {"BREATHER_JOBS": str(work / "jobs.tsv"), "BREATHER_PRESET": preset,
               "BREATHER_SET": settings_text(settings),
               "BREATHER_SIDECAR_PORT": str(port), "BREATHER_STEMS": "1" if stems else "0",
               "BREATHER_STYLE": style, "BREATHER_SEED": str(seed),
               "BREATHER_BREATH_SOUNDS": str(breath_sounds or ""), "BREATHER_VOICE": voice}
        run_with_sidecar("render.scd", env, work, port, limit=600 + sum(len(t) for _, t in texts) / 20,
                         sizes=[len(t.encode("utf-8")) for _, t in texts], plot=plot, progress=progress)
        from breather.offline import takefiles  # only now (see _finish)

        try:
            finished = []
            for i, (name, text) in enumerate(texts):
                if progress is not None:
                    progress.phase(f"writing {name}")
                finished.append(_finish(work / f"take-{i}", name, stems, text, plot, voice))
        except takefiles.ReportError as error:
            raise TakeError(f"the render is incomplete: {error}") from None
        except OSError as error:  # a full disk, most likely
            raise TakeError(f"cannot write the take into {out}: {error.strerror or error}", 2) from None
        return _move_into_place(out, [path for paths in finished for path in paths])


def finished_takes(out: Path) -> dict[str, Path]:
    """The takes that renders killed before their end had finished, in the work folders they
    left in `out` (stale_work_folders), by their tags (see render): their take folders."""
    found: dict[str, Path] = {}
    for work in stale_work_folders(out):
        for folder in sorted(work.glob("take-*")):
            try:
                tag = (folder / TAG_FILE).read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError):
                continue
            if (folder / INFO_FILE).is_file() and (folder / _SOURCE_FILE).is_file():
                found.setdefault(tag, folder)
    return found


def finish_take(folder: Path, name: str, out: Path, plot: bool, voice: str = "") -> list[Path]:
    """The files of the take a killed render finished in `folder` (finished_takes), into `out`
    as the render would have written them; TakeError when they cannot be made from it."""
    try:
        text = (folder / _SOURCE_FILE).read_bytes().decode("utf-8")
        return _move_into_place(out, _finish(folder, name, False, text, plot, voice))
    except (OSError, RuntimeError, ValueError) as error:  # ReportError, soundfile's, a text not UTF-8
        raise TakeError(f"the take in {folder} cannot be used: {error}") from None


def run_with_sidecar(script: str, env: dict[str, str], work: Path, port: int, limit: float, sizes: list[int],
                     plot: bool, progress: Progress | None = None) -> str:
    """Run an offline render's script (``run_sclang``) with a sidecar of its own on `port`, for
    texts of byte `sizes`; its output."""
    # While sclang starts, so does the sidecar (the two take about as long), all but its TTS
    # workers, which start once sclang has compiled its class library (_COMPILED).
    with own_sidecar(port) as (start_tts, stop_sidecar):
        def nrt_begins(job: int) -> None:
            # The last text has all its groups, and the cache keeps their files without
            # the sidecar: it stops, its memory freed for the NRT render, and what writing the
            # take needs loads meanwhile.
            if job == len(sizes) - 1:
                stop_sidecar()
                threading.Thread(target=_load_report, args=(plot,), daemon=True).start()

        return run_sclang(script, env, work, limit=limit, progress=progress, sizes=sizes, on_phase=nrt_begins,
                          on_compiled=start_tts, offline=True)


def _load_report(plot: bool) -> None:
    """Import what writing a take needs: numpy and soundfile (0.2 s), and with `plot` the plotting
    library (about as long as the plot)."""
    from breather.offline import plot as take_plot  # with it takefiles: numpy and soundfile

    if plot:
        take_plot.load_plotting()


def _finish(work: Path, name: str, stems: bool, text: str, plot: bool = True, voice: str = "") -> list[Path]:
    """The four files (and the stems) of the take BreatherRender wrote into `work`, beside it."""
    # report (numpy, soundfile) is imported where it is used, once sclang has gone: the
    # render's own process holds none of it while sclang compiles its class library.
    from breather.offline import report

    take = report.take_from_render(name, text, work, stems, voice)
    files = report.write_take(work, take, sound=None if stems else work / "take.wav", plot_it=plot)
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
    _check_plotting()
    check_output_dir(out)
    try:
        return _move_into_place(out, _finish(work, name, stems, text))
    except (OSError, RuntimeError, ValueError) as error:
        raise TakeError(f"{work} holds no complete render: {error}", 2) from None


def _check_plotting() -> None:
    if not can_plot():
        raise TakeError(PLOT_MISSING)


def default_passage() -> Path:
    """examples/passage.txt of the checkout around the quark (sc/Breather), what ``breather demo``
    says by default."""
    return find_sc_dir().parents[1] / "examples" / "passage.txt"


@contextlib.contextmanager
def own_sidecar(port: int) -> Iterator[tuple[Callable[[], None], Callable[[], None]]]:
    """A sidecar of this run's own, on RENDER_TTS_WORKERS, each group request rendering the next
    PREFETCH_GROUPS at once. It yields two functions: the first lets it start its TTS workers
    (it waits for that, ``serve --tts-after-stdin``), the second stops it before its handle does."""
    proc = subprocess.Popen([sys.executable, "-m", "breather", "serve", "--port", str(port),
                             "--parent-pid", str(os.getpid()), "--prefetch", str(PREFETCH_GROUPS),
                             "--tts-workers", str(RENDER_TTS_WORKERS), "--tts-after-stdin"],
                            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stdin = proc.stdin
    assert stdin is not None

    def start_tts() -> None:
        stdin.close()

    def stop() -> None:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        stdin.close()  # only now: closed before, it would start the TTS workers of a sidecar that stops

    try:
        yield start_tts, stop
    finally:
        stop()


def demo(text: str, out: Path, name: str = "demo", seed: int = DEFAULT_SEED, voice: str = "") -> list[Path]:
    """Play `text` in real time through JACK and record the take into out/demo.*, the breaths
    varied by `seed` as a render's are (demo.scd reads it from $BREATHER_SEED), spoken by
    `voice` ("" for the default; $BREATHER_VOICE): the same seed gives the live take the groups
    and breaths of the offline one."""
    _check_plotting()
    find_sc_dir()
    with work_folder(out, "demo") as work:
        env = {"BREATHER_TEXT_FILE": str(work / "text.txt"), "BREATHER_SERVER_PORT": str(free_port()),
               "BREATHER_SIDECAR_PORT": str(free_port()), "BREATHER_SEED": str(seed), "BREATHER_VOICE": voice}
        (work / "text.txt").write_bytes(text.encode("utf-8"))
        output = run_sclang("demo.scd", env, work, limit=120 + len(text) * 0.3)
        from breather.offline import report, takefiles  # see _finish

        try:
            take = report.take_from_demo(name, text, work, voice)
            files = report.write_take(work, take, sound=work / "demo.wav")
        except (takefiles.ReportError, OSError) as error:
            raise TakeError(f"the demo's take is incomplete: {error}") from None
        summary = re.search(r"DEMO-OK (.*)", output)
        if summary:
            print(f"breather: {summary.group(1)}")
        return _move_into_place(out, files)
