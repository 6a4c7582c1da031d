"""``breather batch``: a take for every line of a table of dialogue lines, resumable.

The lines come from a CSV file (a header row) or a JSON Lines file (one object a line),
chosen by the file's suffix (``.csv``; ``.jsonl`` or ``.ndjson``). Each line has ``id`` (the
take's name: letters, digits, ``.``, ``_`` and ``-``, starting with a letter or a digit, at
most 100 characters) and ``text``, and may have ``speaker`` (a name
looked up in the ``--speakers`` file, a JSON object of speaker names to objects of the same
optional keys: a preset per speaker), ``preset``, ``style``, ``seed``, and any parameter
of BreathParams by name (``capacityLung``, ``prosodyRate``...), as ``breather render
--set`` takes it. Empty cells are as absent; a line's own cells override its speaker's. A
CSV line with more cells than the header has columns is a bad line (a text with a comma
needs quotes); a line whose cells are all empty is as a blank line.

Lines are numbered as the file's lines are (in a CSV the header is line 1, and a line whose
quoted text holds line breaks counts from where it starts); every error about a line says
``FILE, line N: ...``. An id is unique in the file: it names the take's files and its row of
the index, so a file that gives an id twice is refused before anything renders, with both
lines' numbers.

Each line becomes ID.wav, ID-frames.csv, ID-breaths.json, ID-stats.json and (unless
``--no-plot``) ID.png in the output folder, and a row of ``index.jsonl`` there, one JSON
object per input line, in the input's order, with the keys of ``INDEX_KEYS``: ``status`` is
``ok`` or ``error`` (with ``error`` saying why); ``inputs`` are the line's settings after
the speaker's were applied; ``hash`` is a SHA-256 of those inputs, the plot choice and
Breather's version; ``outputs`` the file names; ``stats`` the take's NAME-stats.json.

Resuming: a line whose ``hash`` the index already holds with ``ok`` and whose outputs are
all there is skipped. A bad line gets its error in the index and the others go on.

Lines of the same settings are rendered together, ``CHUNK_LINES`` at a time in one sclang
session (its start-up is most of a short line's time), ``--workers`` sessions at once, each
with its own sidecar. A session that fails is retried a line at a time, so that the error
lands on the line that caused it. The sessions are cut from the input's order alone, not by
the number of workers: espeak-ng's sound of a line depends, by a few samples, on what its
process said before (``takes.PREFETCH_GROUPS``), so the same file gives the same takes with
any ``--workers`` (and a render cache that does not hold the lines already).

Past one machine, ``--scheduler tcp://host:8786`` hands the sessions to a Dask distributed
cluster (the ``dask`` extra): each task runs ``render_chunk`` in a Dask worker's process,
which starts its own sclang and sidecar. When the worker sees the output folder (a shared
folder, mounted at the same path: it finds the marker file this run put there) the takes
are written straight into it; otherwise they are rendered in a folder of the worker's and
come back to this process as files. The index is written here, as without Dask.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import re
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from breather import __version__
from breather.offline import stopping, takes
from breather.offline.progress import Progress
from breather.protocol import DEFAULT_SEED, DEFAULT_STYLE, MAX_SEED, check_style
from breather.sidecar import tts

# The keys of each row of index.jsonl, in this order.
INDEX_KEYS = ("id", "status", "error", "speaker", "inputs", "hash", "version", "outputs", "stats")
INDEX_NAME = "index.jsonl"
# The columns that are not parameters.
KNOWN_COLUMNS = ("id", "text", "speaker", "preset", "style", "seed", "voice")
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
CHUNK_LINES = 8


class BatchError(Exception):
    """The batch cannot start (an unreadable or malformed lines file): exit status 2."""


@dataclass
class Line:
    """One input line, checked: `error` says why it cannot be rendered."""

    number: int
    id: str
    text: str = ""
    speaker: str = ""
    preset: str = "neutral"
    style: str = DEFAULT_STYLE
    seed: int = DEFAULT_SEED
    settings: list[tuple[str, float]] = field(default_factory=list)
    voice: str = ""  # "" for the default voice of the language
    error: str = ""
    source: str = ""  # the lines file

    def problem(self) -> str:
        """The error, with the file and line it is about."""
        return f"{self.source}, line {self.number}: {self.error}"

    def inputs(self) -> dict[str, Any]:
        return {"text": self.text, "preset": self.preset, "style": self.style, "seed": self.seed,
                "settings": dict(self.settings), "voice": self.voice}

    def digest(self, plot: bool) -> str:
        blob = json.dumps({"inputs": self.inputs(), "plot": plot, "version": __version__}, sort_keys=True,
                          ensure_ascii=False).encode("utf-8")
        return hashlib.sha256(blob).hexdigest()

    def group_key(self) -> tuple[str, str, int, str, tuple[tuple[str, float], ...]]:
        return (self.preset, self.style, self.seed, self.voice, tuple(sorted(self.settings)))


@dataclass(frozen=True)
class Row:
    """A raw line of the lines file: its line number in the file, its cells by column, and the
    cells of a CSV line past the header's columns."""

    number: int
    cells: dict[str, Any]
    extra: tuple[str, ...] = ()


def read_rows(path: Path) -> list[Row]:
    """The raw rows of a .csv or .jsonl file; BatchError when the file cannot be read as one."""
    try:
        data = path.read_text(encoding="utf-8")
    except OSError as error:
        raise BatchError(f"cannot read {path}: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise BatchError(f"{path} is not UTF-8 text") from None
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _csv_rows(data, path)
    if suffix in (".jsonl", ".ndjson"):
        rows = []
        for number, text in enumerate(data.splitlines(), 1):
            if not text.strip():
                continue
            try:
                row = json.loads(text)
            except json.JSONDecodeError as error:
                raise BatchError(f"{path}, line {number}: not JSON: {error.msg}") from None
            if not isinstance(row, dict):
                raise BatchError(f"{path}, line {number}: not a JSON object")
            rows.append(Row(number, row))
        return rows
    raise BatchError(f"{path}: give a .csv or a .jsonl file")


def _csv_rows(data: str, path: Path) -> list[Row]:
    reader = csv.reader(io.StringIO(data, newline=""))
    try:
        header = next(reader, None)
        if not header or "id" not in header or "text" not in header:
            raise BatchError(f"{path}: the header row must name the columns id and text")
        twice = sorted({name for name in header if header.count(name) > 1})
        if twice:
            raise BatchError(f"{path}, line 1: the header names {', '.join(map(repr, twice))} twice")
        rows = []
        end = reader.line_num
        for cells in reader:
            start, end = end + 1, reader.line_num
            if any(cell.strip() for cell in cells):
                extra = tuple(cell for cell in cells[len(header):] if cell.strip())
                rows.append(Row(start, dict(zip(header, cells, strict=False)), extra))
        return rows
    except csv.Error as error:
        raise BatchError(f"{path}, line {reader.line_num}: not CSV: {error}") from None


def read_speakers(path: Path | None) -> dict[str, dict[str, Any]]:
    if path is None:
        return {}
    try:
        speakers = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise BatchError(f"cannot read the speakers file {path}: {error}") from None
    if not isinstance(speakers, dict) or not all(isinstance(v, dict) for v in speakers.values()):
        raise BatchError(f"{path}: give a JSON object of speaker names to objects of settings")
    return speakers


def _cell(value: Any) -> str:
    return "" if value is None else str(value).strip()


def check_settings(merged: dict[str, Any], known: Sequence[str]) -> tuple[str, str, int, list[tuple[str, float]]]:
    """A take's preset, style, seed and parameter settings from `merged` (names to values, empty
    ones as absent), every key outside `known` a BreathParams parameter; ValueError says what is wrong."""
    preset = _cell(merged.get("preset")) or "neutral"
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,40}", preset):
        raise ValueError(f"preset {preset[:40]!r} is not a preset name")
    style = check_style(_cell(merged.get("style")) or DEFAULT_STYLE)
    seed_text = _cell(merged.get("seed")) or str(DEFAULT_SEED)
    if not re.fullmatch(r"\d+", seed_text) or int(seed_text) > MAX_SEED:
        raise ValueError(f"seed {seed_text!r} is not a whole number 0..{MAX_SEED}")
    settings = []
    for name, value in merged.items():
        if name in known:
            continue
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9]{0,40}", str(name)):
            raise ValueError(f"{str(name)[:40]!r} is not a parameter name")
        try:
            number_value = float(_cell(value))
        except ValueError:
            raise ValueError(f"{name}: {_cell(value)[:40]!r} is not a number") from None
        if number_value != number_value or number_value in (float("inf"), float("-inf")):
            raise ValueError(f"{name}: {_cell(value)!r} is not a finite number")
        settings.append((str(name), number_value))
    return preset, style, int(seed_text), settings


def check_line(row: Row, speakers: dict[str, dict[str, Any]], voice: str = "", source: str = "") -> Line:
    """A Line from a raw row, with `error` set when it is bad (never raises); `voice` is the
    batch's, for lines whose row and speaker name none; `source` the lines file."""
    cell = _cell
    cells = row.cells
    raw_id = cell(cells.get("id"))
    line = Line(row.number, raw_id, source=source)
    if not ID_PATTERN.fullmatch(raw_id):
        line.error = f"id {raw_id[:100]!r} is not a safe file name (letters, digits, . _ -; at most 100)"
        return line
    if row.extra:
        line.error = (f"{len(row.extra)} more cells than the header has columns, from {row.extra[0][:40]!r} "
                      "(a text with a comma needs quotes)")
        return line
    speaker = cell(cells.get("speaker"))
    merged: dict[str, Any] = {"voice": voice} if voice else {}
    if speaker:
        if speaker not in speakers and speakers:
            line.error = f"speaker {speaker!r} is not in the speakers file"
            return line
        merged.update(speakers.get(speaker, {}))
    merged.update({k: v for k, v in cells.items() if cell(v) != ""})
    line.speaker = speaker
    line.text = "" if cells.get("text") is None else str(cells.get("text"))
    if not line.text.strip():
        line.error = "the text is empty"
        return line
    try:
        line.preset, line.style, line.seed, line.settings = check_settings(merged, KNOWN_COLUMNS)
        line.voice = _cell(merged.get("voice"))
        tts.VoiceSettings(voice=line.voice).check()
    except ValueError as error:
        line.error = str(error)
    return line


def read_lines(path: Path, speakers: Path | None = None, voice: str = "") -> list[Line]:
    """The checked lines of `path`; `voice` is the batch's default (``--voice``). BatchError
    for a file that cannot be read, or that gives an id twice."""
    table = read_speakers(speakers)
    rows = read_rows(path)
    first: dict[str, int] = {}
    for row in rows:
        raw_id = _cell(row.cells.get("id"))
        if raw_id in first:
            said = f"id {raw_id[:100]!r}" if raw_id else "no id"
            raise BatchError(f"{path}, line {row.number}: {said}, as on line {first[raw_id]}: each line needs an id "
                             "of its own (it names the take's files and its row of the index)")
        first[raw_id] = row.number
    return [check_line(row, table, voice, str(path)) for row in rows]


def output_names(line_id: str, plot: bool) -> list[str]:
    names = [f"{line_id}.wav", f"{line_id}-frames.csv", f"{line_id}-breaths.json", f"{line_id}-stats.json"]
    return names + [f"{line_id}.png"] if plot else names


def read_index(out: Path) -> dict[str, dict[str, Any]]:
    """The rows of an earlier run's index, by id ({} when there is none or it is unreadable)."""
    try:
        text = (out / INDEX_NAME).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return {}
    rows = {}
    for entry in text.splitlines():
        try:
            row = json.loads(entry)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("id"), str):
            rows[row["id"]] = row
    return rows


def _done_before(row: dict[str, Any] | None, line: Line, plot: bool, out: Path) -> bool:
    return (row is not None and row.get("status") == "ok" and row.get("hash") == line.digest(plot)
            and all((out / name).is_file() for name in row.get("outputs", [])))


def _row(line: Line, plot: bool, status: str, error: str = "", outputs: list[str] | None = None,
         stats: dict[str, Any] | None = None) -> dict[str, Any]:
    values = {"id": line.id, "status": status, "error": error, "speaker": line.speaker,
              "inputs": line.inputs() if not line.error else {}, "hash": line.digest(plot) if not line.error else "",
              "version": __version__, "outputs": outputs or [], "stats": stats or {}}
    return {key: values[key] for key in INDEX_KEYS}


@dataclass
class Summary:
    total: int
    rendered: int
    skipped: int
    failed: int


Renderer = Callable[[list[Line], Path, bool], None]


def _render_lines(lines: list[Line], out: Path, plot: bool) -> None:
    """One sclang session for lines of the same settings (the default renderer)."""
    first = lines[0]
    takes.render([(line.id, line.text) for line in lines], out, first.preset, first.settings, style=first.style,
                 seed=first.seed, voice=first.voice, plot=plot, tags=[_tag(line, plot) for line in lines])


def _tag(line: Line, plot: bool) -> str:
    """What a line's take is known by in a render's work folder (takes.finished_takes)."""
    return f"{line.id} {line.digest(plot)}"


def _reuse_finished(todo: list[Line], out: Path, plot: bool) -> list[Line]:
    """The lines of `todo` whose takes a killed batch had finished (in the work folders it left
    in `out`), their files made from them as that batch would have. The takes are the same,
    byte for byte: rendered in the session they were cut into, after the same lines."""
    found = takes.finished_takes(out)
    reused = []
    for line in todo:
        folder = found.get(_tag(line, plot))
        if folder is None:
            continue
        try:
            takes.finish_take(folder, line.id, out, plot, line.voice)
        except takes.TakeError:
            continue  # rendered again
        reused.append(line)
    return reused


def render_isolated(lines: list[Line], out: Path, plot: bool, renderer: Renderer = _render_lines) -> dict[str, str]:
    """Render `lines` in one session into `out`; if it fails, each line alone. The error of each
    line that failed, by id ("" for those that worked)."""
    try:
        renderer(lines, out, plot)
    except takes.TakeError as error:
        if len(lines) == 1:
            return {lines[0].id: str(error)}
        errors: dict[str, str] = {}
        for line in lines:
            errors.update(render_isolated([line], out, plot, renderer))
        return errors
    except Exception as error:  # noqa: BLE001 - one bad session must not stop the batch
        return {line.id: f"internal error: {error}" for line in lines}
    return {line.id: "" for line in lines}


def render_chunk(lines: list[Line], out: str, plot: bool, marker: str) -> dict[str, tuple[str, dict[str, bytes]]]:
    """A Dask task: `lines` rendered on this worker. Into `out` when the worker sees it (its
    `marker` file is there): each line's error and no files; else in a folder of its own,
    each line's error and its files' bytes by name."""
    shared = Path(out)
    if (shared / marker).is_file():
        return {line_id: (error, {}) for line_id, error in render_isolated(lines, shared, plot).items()}
    with tempfile.TemporaryDirectory(prefix="breather-batch-") as own:
        errors = render_isolated(lines, Path(own), plot)
        return {line.id: (errors[line.id], {} if errors[line.id] else
                          {name: (Path(own) / name).read_bytes() for name in output_names(line.id, plot)})
                for line in lines}


def _chunks(lines: list[Line]) -> Iterator[list[Line]]:
    """The sessions: lines of the same settings, CHUNK_LINES at a time, in the input's order."""
    groups: dict[tuple[Any, ...], list[Line]] = {}
    for line in lines:
        groups.setdefault(line.group_key(), []).append(line)
    for group in groups.values():
        for i in range(0, len(group), CHUNK_LINES):
            yield group[i:i + CHUNK_LINES]


def run(lines: list[Line], out: Path, workers: int = 1, plot: bool = True, progress: Progress | None = None,
        renderer: Renderer = _render_lines, scheduler: str | None = None) -> Summary:
    """Render every line not done before into `out`, writing index.jsonl as lines finish:
    `workers` sessions at once here, or on the Dask cluster whose scheduler is `scheduler`."""
    try:
        takes.check_output_dir(out)
    except takes.TakeError as error:
        raise BatchError(str(error)) from None
    if len({line.id for line in lines}) != len(lines):
        raise BatchError("the lines' ids are not unique (read_lines refuses such a file)")
    earlier = read_index(out)
    rows: dict[str, dict[str, Any]] = {}
    guard = threading.Lock()
    todo = []
    skipped = 0
    for line in lines:
        if line.error:
            rows[line.id] = _row(line, plot, "error", line.problem())
        elif _done_before(earlier.get(line.id), line, plot, out):
            rows[line.id] = earlier[line.id]
            skipped += 1
        else:
            todo.append(line)
    progress = progress or Progress()
    progress.start(len(lines), "batch")
    progress.update(len(lines) - len(todo))

    def write_index() -> None:
        ordered = [rows.get(line.id) for line in lines]
        text = "".join(json.dumps(r, ensure_ascii=False) + "\n" for r in ordered if r is not None)
        fd, temp = tempfile.mkstemp(dir=out, prefix=".index-", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(temp, out / INDEX_NAME)

    def finished(line: Line, error: str = "") -> None:
        if error:
            row = _row(line, plot, "error", error)
        else:
            names = output_names(line.id, plot)
            try:
                figures = json.loads((out / f"{line.id}-stats.json").read_text(encoding="utf-8"))
            except (OSError, ValueError) as problem:
                row = _row(line, plot, "error", f"the take's statistics are missing: {problem}")
            else:
                row = _row(line, plot, "ok", outputs=names, stats=figures)
        with guard:
            rows[line.id] = row
            write_index()
            progress.advance()

    def render_here(chunk: list[Line]) -> None:
        for line_id, error in render_isolated(chunk, out, plot, renderer).items():
            finished(by_id[line_id], error)

    by_id = {line.id: line for line in todo}
    with guard:
        write_index()
    reused = _reuse_finished(todo, out, plot)
    for line in reused:
        finished(line)
    takes.remove_stale_work_folders(out)
    rendering = [line for line in todo if line.id not in {done.id for done in reused}]
    if scheduler is None:
        _run_here(render_here, list(_chunks(rendering)), workers)
    else:
        _run_on_dask(scheduler, rendering, out, plot, by_id, finished)
    failed = sum(1 for r in rows.values() if r["status"] == "error")
    return Summary(len(lines), len(todo) - sum(1 for line in todo if rows[line.id]["status"] == "error"),
                   skipped, failed)


def _run_here(render_here: Callable[[list[Line]], None], chunks: list[list[Line]], workers: int) -> None:
    """The sessions on `workers` threads. Stopped (a signal) or interrupted, the sessions that
    have not begun never do, and those running are stopped and waited for (stopping)."""
    pool = ThreadPoolExecutor(max_workers=max(1, workers), thread_name_prefix="breather-batch")
    try:
        for future in [pool.submit(render_here, chunk) for chunk in chunks]:
            future.result()
    except BaseException as why:
        with stopping.stopping_all(why):
            pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True)


def _run_on_dask(scheduler: str, todo: list[Line], out: Path, plot: bool, by_id: dict[str, Line],
                 finished: Callable[[Line, str], None]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise BatchError("--scheduler needs Dask distributed: install the dask extra "
                         "(pip install 'breather[dask]')") from None
    marker = f".breather-batch-{os.getpid()}-{threading.get_ident()}"
    (out / marker).write_text("a breather batch is writing here\n")
    try:
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError, ValueError) as error:
            raise BatchError(f"cannot reach the Dask scheduler {scheduler}: {error}") from None
        with client:
            chunks = {}
            for chunk in _chunks(todo):
                future = client.submit(render_chunk, chunk, str(out), plot, marker, pure=False)
                chunks[future.key] = (future, chunk)
            for future in as_completed([f for f, _ in chunks.values()]):
                try:
                    results = future.result()
                except Exception as error:  # noqa: BLE001 - a worker lost: its lines fail, the rest go on
                    for line in chunks[future.key][1]:
                        finished(line, f"the Dask task failed: {error}")
                    continue
                for line_id, (problem, files) in results.items():
                    for name, data in files.items():
                        (out / name).write_bytes(data)
                    finished(by_id[line_id], problem)
    finally:
        (out / marker).unlink(missing_ok=True)
