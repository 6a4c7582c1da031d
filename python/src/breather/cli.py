"""The ``breather`` command line: syllables, breath groups, voices, TTS measurement, the OSC
service, takes (offline renders, batches of them, and the real-time demo), and the tools that read a mirror
(``view``, ``record``, ``keys``, and ``oscquery``, which serves a character's address space).

Each sub-command prints its result on stdout. Bad input (a missing or unreadable file,
text that is not UTF-8, a budget that is not a positive number...) gets one line on
stderr, nothing on stdout, and exit status 2; other failures one line and status 1;
Ctrl-C one line and status 130. The takes (``render``, ``batch``, ``demo``) stop on SIGTERM
and SIGHUP as on Ctrl-C, every process they started ended and their work folders removed:
one line and status 128 + the signal's number (``stopping``).

Each sub-command's parser names its handler (``set_defaults(run=...)``); the argument types
are in ``argtypes``, and ``serve`` hands over to ``service.run``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

# The modules that load numpy (dialogue, report, stats) are imported where they are used: a
# render's own process and its sidecar hold none of it while sclang compiles its class library.
from breather import __version__, argtypes
from breather.clients import keys as keyframes
from breather.offline import batch, progress, stopping, takes
from breather.offline.plotting import PLOT_MISSING, can_plot
from breather.protocol import (
    DEFAULT_LENGTH_UTTERANCE,
    DEFAULT_PORT,
    DEFAULT_RATE,
    DEFAULT_SEED,
    DEFAULT_STYLE,
    MAX_FRAME_RATE,
    MAX_SEED,
    NEURAL_VOICE,
    STYLES,
    URGENCY_FACTOR,
    VISEMES,
    voice_for,
)
from breather.sidecar import cache, groups, service, speech, syllables, tts
from breather.sidecar.visemes import viseme_of

# The exit status of a command stopped by Ctrl-C, as shells give it: 128 + SIGINT.
INTERRUPTED = 128 + signal.SIGINT


class UsageError(Exception):
    """Bad input from the command line; the message is shown as it is."""

    def __init__(self, message: str, status: int = 2):
        super().__init__(message)
        self.status = status


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _style_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--style", type=argtypes.style, default=DEFAULT_STYLE, metavar="S",
                        help=f"how breath groups are placed: {', '.join(STYLES)} (default {DEFAULT_STYLE})")


def _seed_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=argtypes.seed, default=DEFAULT_SEED, metavar="N",
                        help=f"the seed of the breaths' variation, 0..{MAX_SEED}: the same seed, the same take "
                             f"(default {DEFAULT_SEED})")


def _take_voice_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--voice", default="", metavar="ID",
                        help="the voice that speaks, as `breather voices` lists it: e.g. the neural voice "
                             f"{NEURAL_VOICE} (default: espeak-ng's)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="breather", description="Speech breathing for virtual characters.")
    parser.add_argument("--version", action="version", version=f"breather {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    count = commands.add_parser("syllables", help="print the syllable count of each word")
    count.set_defaults(run=_run_syllables)
    count.add_argument("words", nargs="+", metavar="WORD")
    count.add_argument("--lang", type=argtypes.language, default="en", help="language (default en)")

    parse = commands.add_parser("parse", help="split a text into breath groups")
    parse.set_defaults(run=_run_parse)
    parse.add_argument("file", nargs="?", default="-", metavar="FILE|-", help="the text (default: stdin)")
    parse.add_argument("--syllables", type=argtypes.positive_number, default=DEFAULT_LENGTH_UTTERANCE, metavar="N",
                       help="lengthUtterance: the syllable budget of a group "
                            f"(default {DEFAULT_LENGTH_UTTERANCE:.2f}, BreathParams' default)")
    parse.add_argument("--urgency-limit", type=argtypes.limit, default=None, metavar="C",
                       help=f"urgencyLimit in characters (default: {URGENCY_FACTOR:g} times the budget)")
    parse.add_argument("--markers", type=argtypes.markers, default=groups.DEFAULT_MARKERS, metavar="M",
                       help='pause markers in priority order, one character each, \\n for a line break (default "._")')
    parse.add_argument("--lang", type=argtypes.language, default="en", help="language (default en)")
    _style_option(parse)
    parse.add_argument("--json", action="store_true", help="print one JSON array of groups")

    voices = commands.add_parser("voices", help="list the TTS engine's voices: id, name, languages")
    voices.set_defaults(run=_run_voices)
    voices.add_argument("--json", action="store_true", help="print one JSON array of voices")
    voices.add_argument("--tts-engine", default=tts.LISTING_ENGINE, metavar="MODULE:CLASS",
                        help="the TTS engine class (default: espeak-ng and Piper, by voice id)")

    measure = commands.add_parser("measure", help="render one text with TTS and measure it")
    measure.set_defaults(run=_run_measure)
    measure.add_argument("text", metavar="TEXT")
    _voice_options(measure)
    measure.add_argument("--seed", type=argtypes.seed, default=DEFAULT_SEED, metavar="N",
                         help="the character's seed, from which a Piper voice draws its noise: the seed a live "
                              f"character or a take had gives its group's sound (default {DEFAULT_SEED})")
    _cache_options(measure)

    serve = commands.add_parser("serve", help="answer SuperCollider over OSC")
    serve.set_defaults(run=_run_serve)
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to bind (default 127.0.0.1); another than loopback needs --allow-remote")
    serve.add_argument("--allow-remote", action="store_true",
                       help="let --host be an address other machines reach (they can then ask for the groups of "
                            "the texts held): refused without it, warned of with it")
    serve.add_argument("--port", type=argtypes.port, default=DEFAULT_PORT,
                       help=f"UDP port, 0 for any free one (default {DEFAULT_PORT})")
    serve.add_argument("--parent-pid", type=int, default=None, metavar="PID",
                       help="exit when this process (the sclang that started us) is gone")
    serve.add_argument("--tts-workers", type=argtypes.count, default=2, metavar="N", help="TTS processes (default 2)")
    serve.add_argument("--prefetch", type=argtypes.lookahead, default=0, metavar="N",
                       help="with each group, render the next N on the TTS workers at once (faster, but the "
                            "sound then depends on timing: default 0)")
    serve.add_argument("--tts-after-stdin", action="store_true",
                       help="start the TTS workers (and load numpy and the dictionary) only once stdin is closed; "
                            "requests wait for them meanwhile (breather render closes it when sclang has compiled "
                            "its class library, so that the two do not make one peak of memory)")
    serve.add_argument("--inbox", default=None, metavar="DIR",
                       help="the private folder clients put texts into (default: the cache's inbox/)")
    serve.add_argument("--log-file", default=None, metavar="PATH",
                       help="the sidecar's log, rotated (default: sidecar-PORT.log in the user's state folder)")
    _cache_options(serve)

    render = commands.add_parser("render", help="render texts offline (NRT), four files for each")
    render.set_defaults(run=_run_render)
    render.add_argument("files", nargs="+", metavar="FILE", help="texts (UTF-8), rendered in one session")
    render.add_argument("--out", required=True, metavar="DIR", help="output folder")
    render.add_argument("--preset", default="neutral", metavar="NAME",
                        help="a preset of BreathParams (its help lists them), e.g. calm (default neutral)")
    render.add_argument("--set", action="append", default=[], type=argtypes.setting, metavar="name=value",
                        help="a BreathParams value, e.g. capacityLung=80 (repeatable)")
    render.add_argument("--stems", action="store_true", help="also keep NAME-stems.wav (sound, controls, speech)")
    render.add_argument("--dialogue", action="store_true",
                        help="each FILE is a dialogue script (NAME: line, @NAME preset=... for the cast): one take, "
                             "NAME.wav the mix and NAME-C.wav a stem per character C; the options above are the "
                             "cast's defaults (see README)")
    _seed_option(render)
    render.add_argument("--breath-sounds", default=None, metavar="DIR",
                        help="a folder of in-breath recordings, nose*.wav and mouth*.wav (default: sounds/breaths)")
    _style_option(render)
    _take_voice_option(render)
    _run_options(render)

    batch = commands.add_parser("batch", help="a take for every line of a CSV or JSON Lines file, resumable")
    batch.set_defaults(run=_run_batch)
    batch.add_argument("lines", metavar="LINES", help="lines.csv or lines.jsonl: id, text, and optionally speaker, "
                                                       "preset, style, seed and any parameter")
    batch.add_argument("--out", required=True, metavar="DIR", help="output folder (takes and index.jsonl)")
    batch.add_argument("--workers", type=argtypes.count, default=1, metavar="N",
                       help="sclang sessions at once, each with its own sidecar (default 1)")
    batch.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                       help="render on this Dask distributed cluster instead (the dask extra)")
    batch.add_argument("--speakers", default=None, metavar="FILE",
                       help="a JSON object of speaker names to their preset, style, seed, voice and parameters")
    _take_voice_option(batch)
    _run_options(batch)

    finish = commands.add_parser("report", help="make the four files of a take from what BreatherRender wrote")
    finish.set_defaults(run=_run_report)
    finish.add_argument("work", metavar="WORK", help="the folder BreatherRender wrote into (with text.txt)")
    finish.add_argument("--name", required=True, help="the take's name")
    finish.add_argument("--out", required=True, metavar="DIR", help="output folder")
    finish.add_argument("--stems", action="store_true", help="the render wrote stems.wav")

    demo = commands.add_parser("demo", help="play a text in real time and record the take")
    demo.set_defaults(run=_run_demo)
    demo.add_argument("--text", default=None, help="what to say (default: examples/passage.txt)")
    demo.add_argument("--text-file", default=None, metavar="FILE", help="a file to say")
    demo.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    _seed_option(demo)
    _take_voice_option(demo)

    view = commands.add_parser(
        "view", help="a web page that draws what a mirror sends",
        description="Listen for a mirror on --osc-port (in sclang: b.addClient(NetAddr(\"127.0.0.1\", PORT))) and "
                    "serve a page at http://127.0.0.1:HTTP-PORT/ that draws each character: chest and belly, head "
                    "pitch, nostrils, mouth, the state and a subtitle of the group being spoken. Frames and events "
                    "are shown at their time tags. Runs until Ctrl-C or SIGTERM.")
    view.set_defaults(run=_run_view)
    _listen_options(view)
    view.add_argument("--http-host", default="127.0.0.1", metavar="HOST",
                      help="address to serve the page on (default 127.0.0.1)")
    view.add_argument("--http-port", type=argtypes.port, default=8090, metavar="H",
                      help="HTTP port of the page, 0 for any free one (default 8090)")

    record = commands.add_parser(
        "record", help="write every frame and event of a mirror to a JSON-lines file",
        description="Listen for a mirror on --osc-port and write every frame and event, one JSON object a line, "
                    "with its time tag and arrival time (Unix seconds), until Ctrl-C, SIGTERM or --seconds. "
                    "The first line is a header; see `breather keys` for keyframes from it.")
    record.set_defaults(run=_run_record)
    _listen_options(record)
    record.add_argument("--out", required=True, metavar="FILE", help="the take to write (.jsonl), - for stdout")
    record.add_argument("--seconds", type=argtypes.positive_number, default=None, metavar="N",
                        help="stop after N seconds (default: run until interrupted)")

    query = commands.add_parser(
        "oscquery", help="serve a character's address space over OSCQuery (sclang's b.publish starts it)",
        description="Serve the OSCQuery tree of one mirror client, described by sclang (BreatherOSCQuery), on "
                    "HTTP port PORT, receive that client's frames on UDP port PORT (their latest values are each "
                    "method's VALUE; a WebSocket on PORT streams them: LISTEN), and advertise the service as "
                    "_oscjson._tcp with zeroconf. Runs until Ctrl-C, SIGTERM or the end of --parent-pid.")
    query.set_defaults(run=_run_oscquery)
    query.add_argument("--description", required=True, metavar="FILE", help="the client's description (JSON)")
    query.add_argument("--port", type=argtypes.fixed_port, required=True, metavar="PORT",
                       help="TCP port of the HTTP server and UDP port of the mirror client (1..65535)")
    query.add_argument("--host", default="127.0.0.1", help="address to bind and advertise (default 127.0.0.1)")
    query.add_argument("--parent-pid", type=int, default=None, metavar="PID",
                       help="stop when this process (sclang) is gone")
    query.add_argument("--no-zeroconf", action="store_true", help="serve without advertising the service")

    keys = commands.add_parser(
        "keys", help="keyframes at an animation frame rate, from a recording or a frames CSV",
        description="Resample a take onto a grid of --fps frames a second, linearly, per character: from a "
                    "recording of `breather record` (take.jsonl, timed by its time tags) or from the NAME-frames.csv "
                    "of `breather render` or `breather demo`. The state is held, not interpolated; breath groups "
                    "come along as markers (JSON). A take with the mouth adds jaw and visemeBlend (interpolated) and "
                    "viseme and visemeNext (Oculus viseme indices, held); --mouth rhubarb writes Rhubarb Lip Sync's "
                    "files of them instead. examples/blender_import_breath.py keys a Blender rig from the JSON.")
    keys.set_defaults(run=_run_keys)
    keys.add_argument("take", metavar="TAKE", help="take.jsonl (breather record) or NAME-frames.csv")
    keys.add_argument("--fps", type=argtypes.fps, default=24.0, metavar="F",
                      help=f"frames per second of the keys: 24, 25, 30, 50, 60 or any up to {MAX_FRAME_RATE} "
                           "(default 24)")
    keys.add_argument("--format", choices=list(keyframes.FORMATS), default=None, help="json (default) or csv")
    keys.add_argument("--clock", choices=list(keyframes.CLOCKS), default="tag",
                      help="a recording's timeline: tag (time tags, arrival when none; default) or mirror "
                           "(the time each frame carries)")
    keys.add_argument("--out", default="-", metavar="FILE",
                      help="where to write (default stdout); with --mouth rhubarb the files' PREFIX")
    keys.add_argument("--mouth", choices=["rhubarb"], default=None,
                      help="rhubarb: write Rhubarb Lip Sync's mouth shapes (A-H, X) of the take's visemes instead "
                           "of keys, as Rhubarb does: PREFIX.tsv, PREFIX.json and PREFIX.dat (Moho switch data at "
                           "--fps, 24..100), PREFIX-NAME.* for each of several characters; needs --out PREFIX")
    keys.add_argument("--mouth-table", default=None, metavar="FILE",
                      help="with --mouth rhubarb: a JSON object of viseme names and Rhubarb shapes over the "
                           'default table (breather.clients.rhubarb.VISEME_SHAPES), e.g. {"nn": "H"}')
    keys.add_argument("--sound", default=None, metavar="FILE",
                      help="with --mouth rhubarb: the soundFile of the JSON's metadata (default NAME.wav beside "
                           "NAME-frames.csv, when it is there)")
    return parser


def _run_options(parser: argparse.ArgumentParser) -> None:
    """The options of the commands that make takes offline (render, batch)."""
    parser.add_argument("--no-plot", action="store_true", help="write no NAME.png (faster; needs no matplotlib)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar (there is none unless stderr is a "
                                                               "terminal)")


def _listen_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--osc-host", default="127.0.0.1", metavar="HOST",
                        help="address to receive the mirror on (default 127.0.0.1)")
    parser.add_argument("--osc-port", type=argtypes.port, default=9000, metavar="P",
                        help="UDP port the mirror sends to, 0 for any free one (default 9000)")



def _voice_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rate", type=argtypes.positive_number, default=float(DEFAULT_RATE), metavar="R",
                        help=f"speech rate in words per minute (default {DEFAULT_RATE:g})")
    parser.add_argument("--volume", type=float, default=1.0, metavar="V", help="TTS volume 0..1 (default 1)")
    parser.add_argument("--voice", default="", metavar="ID",
                        help=f"a TTS voice id (default: espeak-ng's; the neural one is {NEURAL_VOICE})")


def _cache_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cache", default=None, metavar="DIR", help="render cache directory")
    parser.add_argument("--cache-max-mb", type=argtypes.positive_number, default=512, metavar="MB",
                        help="bound of the render cache (default 512)")
    parser.add_argument("--tts-timeout", type=argtypes.positive_number, default=tts.DEFAULT_TIMEOUT, metavar="S",
                        help=f"seconds a render may take (default {tts.DEFAULT_TIMEOUT:g})")
    parser.add_argument("--tts-engine", default=tts.DEFAULT_ENGINE, metavar="MODULE:CLASS",
                        help="the TTS engine class (default: espeak-ng and Piper, by voice id)")


def _renderer(args: argparse.Namespace, workers: int, start: bool = True) -> speech.SpeechRenderer:
    try:
        store = cache.RenderCache(args.cache, int(args.cache_max_mb * 1024 * 1024))
    except OSError as error:
        raise UsageError(f"cannot use cache directory {args.cache}: {error.strerror or error}") from None
    _load_engine(args.tts_engine)
    pool = tts.TTSPool(workers, args.tts_engine, args.tts_timeout, start=start)
    return speech.SpeechRenderer(store, pool)


def _load_engine(spec: str) -> None:
    try:
        tts.load_engine_class(spec)
    except (ValueError, ImportError, AttributeError) as error:
        raise UsageError(f"cannot load TTS engine {spec!r}: {error}") from None


def _read_text(name: str) -> str:
    try:
        if name == "-":
            data = sys.stdin.buffer.read()
        else:
            with open(name, "rb") as handle:
                data = handle.read()
    except OSError as error:
        raise UsageError(f"cannot read {name}: {error.strerror or error}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        where = "standard input" if name == "-" else name
        raise UsageError(f"{where} is not valid UTF-8 (byte {error.start})") from None


def _run_syllables(args: argparse.Namespace) -> str:
    return "".join(f"{word}\t{syllables.count_word(word, args.lang)}\n" for word in args.words)


def _run_parse(args: argparse.Namespace) -> str:
    text = _read_text(args.file)
    found = groups.breath_groups(text, args.syllables, args.urgency_limit, args.markers, args.lang, args.style)
    if args.json:
        return json.dumps([g.as_dict() for g in found], ensure_ascii=False) + "\n"
    # A line break ("\n", a paragraph end or the marker) is shown as \n: one group, one line.
    shown = [g.brk.replace("\n", "\\n") for g in found]
    lines = [f"{g.start:>7} {g.end:>7} {g.syllables:>3} {brk:<4} {g.spoken}\n"
             for g, brk in zip(found, shown, strict=True)]
    return "".join(lines)


def _run_voices(args: argparse.Namespace) -> str:
    """One voice a line, ``id<TAB>name<TAB>languages<TAB>engine`` (languages comma-separated):
    sclang's ``Breather.voices`` parses exactly this."""
    _load_engine(args.tts_engine)
    try:
        worker = tts.TTSWorker(args.tts_engine)
    except tts.TTSError as error:
        raise UsageError(str(error), status=1) from None
    found = worker.voices
    worker.close()
    if args.json:
        listed = [{"id": v.id, "name": v.name, "languages": list(v.languages), "engine": v.engine} for v in found]
        return json.dumps(listed, ensure_ascii=False) + "\n"
    lines = []
    for v in found:
        languages = ",".join(_field(lang).replace(",", "") for lang in v.languages)
        lines.append(f"{_field(v.id)}\t{_field(v.name)}\t{languages}\t{_field(v.engine)}\n")
    return "".join(lines)


def _field(text: str) -> str:
    """A field of the plain voice list, on one line and without tabs: its format holds."""
    return " ".join(text.split())


def _run_measure(args: argparse.Namespace) -> str:
    settings = tts.VoiceSettings(args.rate, args.volume, voice_for(args.voice), args.seed)
    try:
        settings.check()
    except ValueError as error:
        raise UsageError(str(error)) from None
    renderer = _renderer(args, workers=1)
    try:
        spoken = groups.spoken_text(args.text)
        result = renderer.render(spoken, syllables.count_text(spoken), settings)
        phones = result.phones
        if phones is None and result.mouth:  # a cached render: its mouth is kept, not its phones
            phones = renderer.phones(spoken, settings)
    finally:
        renderer.close()
    if result.status == "estimated":
        raise UsageError(f"could not render: {result.message}")
    listed = [[round(start, 6), round(end, 6), name, VISEMES[viseme_of(name)]] for start, end, name in phones or []]
    fields = {"path": result.path, "duration": result.duration, "speech_start": result.speech_start,
              "speech_end": result.speech_end, "status": result.status, "spoken": spoken, "mouth": result.mouth,
              "phones": listed}
    return json.dumps(fields, ensure_ascii=False) + "\n"


def _run_serve(args: argparse.Namespace) -> str:
    try:
        service.run(lambda start: _renderer(args, workers=args.tts_workers, start=start), args.host, args.port,
                    prefetch=args.prefetch, inbox=Path(args.inbox) if args.inbox else None,
                    log_file=Path(args.log_file) if args.log_file else None, parent_pid=args.parent_pid,
                    tts_after_stdin=args.tts_after_stdin, allow_remote=args.allow_remote)
    except service.StartError as error:
        raise UsageError(str(error)) from None
    return ""


def _run_render(args: argparse.Namespace) -> str:
    if args.dialogue:
        return _run_dialogue(args)
    texts = []
    for name in args.files:  # every file is read and checked before anything is rendered
        text = _read_text(name)
        if not text.strip():
            raise UsageError(f"{name} has nothing to say")
        texts.append((os.path.splitext(os.path.basename(name))[0] or "take", text))
    _check_voice(args.voice)
    bar = progress.Progress.for_terminal(args.quiet)
    try:
        files = takes.render(texts, Path(args.out), args.preset, args.set, args.stems, style=args.style,
                             seed=args.seed, breath_sounds=_breath_sounds(args.breath_sounds), plot=not args.no_plot,
                             progress=bar, voice=args.voice)
    except takes.TakeError as error:
        raise UsageError(str(error), error.status) from None
    finally:
        bar.close()
    return _files_and_stats(files)


def _run_dialogue(args: argparse.Namespace) -> str:
    """``render --dialogue``: every script is read and checked, then each rendered in a session of its own."""
    if args.stems:
        raise UsageError("--dialogue writes a stem per character; --stems is for takes of one text")
    from breather.offline import dialogue

    _check_voice(args.voice)
    defaults = dialogue.Character("", args.preset, args.style, args.seed, args.voice, settings=list(args.set))
    scripts = {}
    for name in args.files:
        take = os.path.splitext(os.path.basename(name))[0] or "take"
        if take in scripts:
            raise UsageError(f"two scripts would make takes of one name: {take}")
        try:
            scripts[take] = dialogue.parse_script(_read_text(name), name, defaults)
            dialogue.check_voices(scripts[take])
        except dialogue.ScriptError as error:
            raise UsageError(str(error)) from None
        except tts.TTSError as error:
            raise UsageError(str(error), status=1) from None
    sounds = _breath_sounds(args.breath_sounds)
    files: list[Path] = []
    for take, script in scripts.items():
        bar = progress.Progress.for_terminal(args.quiet)
        try:
            files += dialogue.render(script, take, Path(args.out), sounds, plot=not args.no_plot, progress=bar)
        except takes.TakeError as error:
            raise UsageError(str(error), error.status) from None
        finally:
            bar.close()
    return _files_and_stats(files)


def _run_batch(args: argparse.Namespace) -> str:
    _check_voice(args.voice)
    try:
        lines = batch.read_lines(Path(args.lines), Path(args.speakers) if args.speakers else None, args.voice)
    except batch.BatchError as error:
        raise UsageError(str(error)) from None
    if not lines:
        raise UsageError(f"{args.lines} holds no lines")
    if not args.speakers and any(line.speaker for line in lines):
        sys.stderr.write(f"breather: warning: {args.lines} names speakers, and no --speakers file says who they "
                         "are: their lines get the defaults\n")
    if not args.no_plot and not can_plot():
        raise UsageError(PLOT_MISSING, 1)
    bar = progress.Progress.for_terminal(args.quiet, unit="lines")
    try:
        summary = batch.run(lines, Path(args.out), args.workers, plot=not args.no_plot, progress=bar,
                            scheduler=args.scheduler)
    except batch.BatchError as error:
        raise UsageError(str(error)) from None
    finally:
        bar.close()
    index = Path(args.out) / batch.INDEX_NAME
    line = (f"breather: {summary.total} lines: {summary.rendered} rendered, {summary.skipped} done before, "
            f"{summary.failed} failed; index {index}\n")
    if summary.failed:
        sys.stderr.write(line)
        raise UsageError(f"{summary.failed} of {summary.total} lines failed (their errors are in {index})", 1)
    return line


def _check_voice(voice: str) -> None:
    """UsageError for a --voice that is no voice id, or that the TTS engine does not have: before
    anything is spoken (the sidecar would speak the take without it, in estimated times)."""
    if not voice:
        return
    try:
        tts.VoiceSettings(voice=voice).check()
        worker = tts.TTSWorker(tts.LISTING_ENGINE)
        try:
            tts.resolve_voice(voice, worker.voices)
        finally:
            worker.close()
    except ValueError as error:
        raise UsageError(f"--voice: {error}") from None
    except tts.TTSError as error:  # a voice it does not have is bad input; an engine that fails is not
        status = 2 if isinstance(error, tts.TTSRequestError) else 1
        raise UsageError(f"--voice {voice}: {error}", status=status) from None


def _breath_sounds(folder: str | None) -> Path | None:
    if folder is None:
        return None
    path = Path(folder).expanduser().absolute()
    if not path.is_dir():
        raise UsageError(f"--breath-sounds {folder}: not a folder")
    return path


def _run_report(args: argparse.Namespace) -> str:
    try:
        files = takes.finish_render(Path(args.work), args.name, Path(args.out), args.stems)
    except takes.TakeError as error:
        raise UsageError(str(error), error.status) from None
    return _files_and_stats(files)


def _run_demo(args: argparse.Namespace) -> str:
    if args.text is not None and args.text_file is not None:
        raise UsageError("give --text or --text-file, not both")
    if args.text is not None:
        text = args.text
    else:
        text = _read_text(args.text_file or str(_default_passage()))
    if not text.strip():
        raise UsageError("there is nothing to say")
    _check_voice(args.voice)
    try:
        files = takes.demo(text, Path(args.out), seed=args.seed, voice=args.voice)
    except takes.TakeError as error:
        raise UsageError(str(error), error.status) from None
    return _files_and_stats(files)


def _run_view(args: argparse.Namespace) -> str:
    from breather.clients import viewer  # websockets is imported only here

    def started(running: viewer.Viewer) -> None:
        port = running.osc_port
        print(f"breather: viewing at {running.url} (mirror to {running.osc_host}:{port}: in sclang, "
              f'b.addClient(NetAddr("127.0.0.1", {port})))', flush=True)

    try:
        viewer.view(args.osc_host, args.osc_port, args.http_host, args.http_port, started)
    except OSError as error:
        raise UsageError(f"cannot listen (OSC {args.osc_host}:{args.osc_port}, HTTP {args.http_host}:"
                         f"{args.http_port}): {error.strerror or error}") from None
    return ""


def _run_record(args: argparse.Namespace) -> str:
    from breather.clients import mirror, record

    try:
        sock = mirror.listen_socket(args.osc_host, args.osc_port)
    except OSError as error:
        raise UsageError(f"cannot listen on {args.osc_host}:{args.osc_port}: {error.strerror or error}") from None
    to_stdout = args.out == "-"
    try:
        out = sys.stdout if to_stdout else open(args.out, "w", encoding="utf-8")
    except OSError as error:
        sock.close()
        raise UsageError(f"cannot write {args.out}: {error.strerror or error}") from None
    talk = sys.stderr if to_stdout else sys.stdout
    host, port = sock.getsockname()[:2]
    print(f"breather: recording {host}:{port} into {args.out} (Ctrl-C ends)", file=talk, flush=True)
    try:
        summary = record.record(args.osc_host, args.osc_port, out, args.seconds, sock=sock)
    finally:
        if not to_stdout:
            out.close()
    print(summary.line(args.out), file=talk, flush=True)
    return ""


def _run_oscquery(args: argparse.Namespace) -> str:
    from breather.clients import oscquery  # zeroconf and websockets are imported only here
    from breather.clients.oscquery_tree import Description, DescriptionError

    service.close_inherited_sockets()  # first: sclang's UDP port must not stay open in us
    try:
        description = Description.from_json(Path(args.description).read_text(encoding="utf-8"))
    except OSError as error:
        raise UsageError(f"cannot read the description {args.description}: {error.strerror or error}") from None
    except (UnicodeDecodeError, DescriptionError) as error:
        raise UsageError(f"bad description {args.description}: {error}") from None

    def started(running: oscquery.OSCQueryServer) -> None:
        advertised = f", advertised as {running.service_name!r}" if running.service_name else ""
        print(f"breather: OSCQuery of {description.name} ({description.format}) at {running.url}, mirror on UDP "
              f"{running.host}:{running.port}{advertised}", flush=True)

    try:
        oscquery.serve_oscquery(description, args.host, args.port, not args.no_zeroconf, args.parent_pid, started)
    except OSError as error:
        raise UsageError(f"cannot serve OSCQuery on {args.host}:{args.port} (TCP and UDP): "
                         f"{error.strerror or error}") from None
    return ""


def _run_keys(args: argparse.Namespace) -> str:
    if args.mouth == "rhubarb":
        return _run_rhubarb(args)
    for option, value in (("--mouth-table", args.mouth_table), ("--sound", args.sound)):
        if value is not None:
            raise UsageError(f"{option} goes with --mouth rhubarb")
    try:
        tracks = keyframes.read_take(Path(args.take), args.clock)
        document = keyframes.keyframes(tracks, args.fps, args.clock, source=Path(args.take).name)
    except keyframes.KeysError as error:
        raise UsageError(str(error)) from None
    text = keyframes.to_csv(document) if args.format == "csv" else keyframes.to_json(document)
    if args.out == "-":
        return text
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as error:
        raise UsageError(f"cannot write {args.out}: {error.strerror or error}") from None
    counts = ", ".join(f"{name} {len(c['keys'])}" for name, c in document["characters"].items())
    return f"{args.out}: keys at {args.fps:g} fps: {counts}\n"


def _run_rhubarb(args: argparse.Namespace) -> str:
    """`breather keys --mouth rhubarb`: the take's Rhubarb files, all written or none."""
    from breather.clients import rhubarb

    if args.format is not None:
        raise UsageError("--mouth rhubarb writes Rhubarb's own formats (tsv, json, dat): leave out --format")
    if args.out == "-":
        raise UsageError("--mouth rhubarb writes three files (PREFIX.tsv, .json, .dat): give --out PREFIX")
    take = Path(args.take)
    try:
        table = rhubarb.read_mouth_table(Path(args.mouth_table)) if args.mouth_table else None
        rhubarb.check_fps(args.fps)
        tracks = keyframes.read_take(take, args.clock)
    except keyframes.KeysError as error:
        raise UsageError(str(error)) from None
    sound = args.sound if args.sound is not None else rhubarb.sound_beside(take)
    try:
        texts, left_out = rhubarb.export(tracks, args.out, args.fps, table, sound_file=sound)
    except keyframes.KeysError as error:
        raise UsageError(f"{take}: {error}") from None
    try:
        rhubarb.write_all(texts)
    except OSError as error:
        raise UsageError(f"cannot write {args.out}: {error.strerror or error}") from None
    without = f" ({', '.join(left_out)}: no visemes, left out)" if left_out else ""
    return "".join(f"{path}\n" for path in texts) + f"Rhubarb mouth shapes at {args.fps:g} fps{without}\n"


def _files_and_stats(files: list[Path]) -> str:
    """The paths of a command's takes, one a line, then each take's statistics as plain lines."""
    from breather.offline import stats

    lines = [f"{path}\n" for path in files]
    suffix = "-stats.json"
    for path in files:
        if path.name.endswith(suffix):
            figures = json.loads(path.read_text(encoding="utf-8"))
            lines += [f"{line}\n" for line in stats.summary_lines(path.name[:-len(suffix)], figures)]
    return "".join(lines)


def _default_passage() -> Path:
    try:
        return takes.default_passage()
    except takes.TakeError as error:
        raise UsageError(f"{error}; or give --text or --text-file", error.status) from None


# The commands that make takes through sclang: SIGTERM and SIGHUP stop them as Ctrl-C does.
_TAKES = (_run_render, _run_batch, _run_demo)


def main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="breather: %(message)s")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.run in _TAKES:
            with stopping.handle_signals():
                output = args.run(args)
        else:
            output = args.run(args)
    except UsageError as error:
        print(f"breather: {error}", file=sys.stderr)
        return error.status
    except KeyboardInterrupt:
        print("breather: interrupted", file=sys.stderr)
        return INTERRUPTED
    except stopping.Stopped as stopped:
        print(f"breather: {stopped}", file=sys.stderr)
        return 128 + stopped.signum
    sys.stdout.write(output)
    return 0
