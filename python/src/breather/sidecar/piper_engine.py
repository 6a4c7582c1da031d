"""Piper, a neural voice on onnxruntime, behind the sidecar's engine interface.

``PiperEngine.render(text, path, rate, volume, voice, seed)`` writes one 16-bit mono WAV at the
voice's own sample rate (22,050 Hz for the shipped voice; other voices may have 16,000): the
chunks Piper gives, one a sentence, joined. Each model is loaded once per worker process, at
its first use (or ahead, ``load``), and kept by its path.

**Deterministic noise.** A Piper (VITS) graph draws its noise in ``RandomNormalLike`` nodes:
one for the durations (2 values a phoneme id) and one for the flow (192 values a frame of 256
samples). Their generators advance with every call, so a group would depend on what the worker
said before. At load the graph is rewritten (``rewrite_noise``): each such node's output is
replaced by the first elements of a new float input, ``breather_noise_K``, reshaped to the
node's input's shape (Shape -> ReduceProd -> Slice -> Pad -> Reshape; the Pad makes a short
input safe, and the element count goes out as ``breather_noise_K_count``, so that a group that
would need more noise than was given is refused, never played with zeros). Each render fills
the inputs with standard-normal samples from numpy's generator, seeded by a hash of the
character's seed, the text, the length scale and the voice id (``piper_voices.noise_seed``):
the same distribution as the graph's own, at the voice's default noise scales, so the voice
keeps its expressiveness. Which input is per phoneme id and which per frame, and how many
values each takes, is found at load by a probe run (``_probe``), which also warms the session.

**Phones.** The graph computes each phoneme id's length in frames (``ceil(exp(logw) * length
scale)``, a ``Ceil`` node whose output the alignment path's ``CumSum`` and the length's
``ReduceSum`` read) but does not output it. At load that tensor is made an output too
(``add_durations_output``: the ``Ceil`` node found by its op type and what reads it, not by its
name), so each run gives the frames of every id, which sum to the sentence's frames exactly;
``piper_phones`` turns them into phones, each sentence offset by the sound before it. A graph
with no such node (a voice that is not VITS-like) is not refused: it speaks, and its renders
have no phones (so no mouth track), with a warning at load.

**The rewritten graph is kept** in the user's cache folder (``rewritten_path``: named by the
voice file's path, tagged by its size and time, its config's, ``REWRITE_VERSION`` and onnx's
version), and a worker loads its session from that file: the model is parsed and rewritten only
the first time, and a loading worker never holds the model, its rewritten bytes and the session
at once (measured: a worker's peak 161 MB loading from the kept file, 327 MB rewriting, which
kept a Piper render's processes over 500 MB).

**Two threads.** onnxruntime takes every core by default; a session runs on ``THREADS``
threads, niced with its worker (``tts.WORKER_NICENESS``), so that the audio server is served
first whatever the workers do.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import hashlib
import json
import logging
import math
import os
import wave
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import onnxruntime
import platformdirs
from onnx import TensorProto, helper
from piper import PiperVoice, SynthesisConfig
from piper.config import PiperConfig

from breather.protocol import DEFAULT_RATE
from breather.sidecar import piper_voices
from breather.sidecar.measure import THRESHOLD_DB
from breather.sidecar.piper_phones import sentence_phones
from breather.sidecar.tts import SAMPLE_BYTES, Phones, TTSError, TTSRequestError, Voice

log = logging.getLogger("breather.piper")

REQUIRED_INPUTS = ("input", "input_lengths", "scales")
# What rewrite_noise and add_durations_output make of a graph: part of the kept graph's name, so
# that a change to them makes every voice's graph anew.
REWRITE_VERSION = 1
NOISE_INPUT = "breather_noise_{}"
NOISE_COUNT = "breather_noise_{}_count"
DURATIONS_OUTPUT = "breather_durations"  # the frames of each phoneme id (add_durations_output)
# What reads the durations tensor in a VITS graph: the alignment path and the total length.
DURATION_READERS = ("CumSum", "ReduceSum")
# The noise given covers this much speech in one sentence, at any rate: the flow's values for
# 60 s of frames, and the durations' for MAX_PHONEME_IDS phoneme ids (60 s at 450 words a
# minute is some 6,000 of them; a group is a few seconds).
NOISE_SECONDS = 60.0
MAX_PHONEME_IDS = 8192
MAX_VALUES_PER_ID = 8  # more values a phoneme id than this: a noise of frames, not of ids
PROBE_TEXT = "Hello there."
# Piper leaves a floor of a few 16-bit steps after the speech, where espeak-ng's files are silent:
# past this long after the last voiced sample (measure.THRESHOLD_DB) its samples are set to 0, so
# that a take is silent between a character's groups (the decay before it is kept).
TAIL_SECONDS = 0.05


# Two threads say a group 1.7 times as fast as one (measured: 0.62 s and 0.36 s for 6.5 s of
# speech on 2 cores): a text's first group, said while the character breathes in for it
# (0.4 s + 21 ms a syllable), then comes before the inspiration ends.
THREADS = 2


def session_options() -> onnxruntime.SessionOptions:
    """``THREADS`` threads for an operator, one operator at a time."""
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = THREADS
    options.inter_op_num_threads = 1
    options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
    return options


def rewrite_noise(model: onnx.ModelProto) -> int:
    """Replace every RandomNormalLike node of the graph by noise fed from outside (see the
    module's words); returns how many there were (input K for the K-th, in graph order)."""
    graph = model.graph
    nodes = list(graph.node)
    del graph.node[:]
    count = 0
    for node in nodes:
        if node.op_type != "RandomNormalLike":
            for attribute in node.attribute:
                if attribute.type in (onnx.AttributeProto.GRAPH, onnx.AttributeProto.GRAPHS) and any(
                        n.op_type == "RandomNormalLike" for g in _subgraphs(attribute) for n in g.node):
                    raise ValueError("it draws noise inside a subgraph")
            graph.node.append(node)
            continue
        attributes = {a.name: helper.get_attribute_value(a) for a in node.attribute}
        if attributes.get("dtype", TensorProto.FLOAT) != TensorProto.FLOAT:
            raise ValueError("it draws noise that is not float")
        graph.node.extend(_fed_noise(count, node.input[0], node.output[0], float(attributes.get("mean", 0.0)),
                                     float(attributes.get("scale", 1.0)), graph))
        count += 1
    return count


def add_durations_output(model: onnx.ModelProto) -> bool:
    """Output the frames of each phoneme id as ``DURATIONS_OUTPUT`` (see the module's words);
    False when the graph has no ``Ceil`` node read by a ``CumSum`` or ``ReduceSum`` (then one lone
    ``Ceil`` is taken), or more than one."""
    graph = model.graph
    ceils = [n for n in graph.node if n.op_type == "Ceil"]
    readers: dict[str, set[str]] = {}
    for node in graph.node:
        for name in node.input:
            readers.setdefault(name, set()).add(node.op_type)
    found = [n for n in ceils if readers.get(n.output[0], set()) & set(DURATION_READERS)]
    if not found and len(ceils) == 1:
        found = ceils
    if len(found) != 1:
        return False
    graph.node.append(helper.make_node("Identity", [found[0].output[0]], [DURATIONS_OUTPUT]))
    graph.output.append(helper.make_tensor_value_info(DURATIONS_OUTPUT, TensorProto.FLOAT, None))
    return True


def _subgraphs(attribute: onnx.AttributeProto) -> list[onnx.GraphProto]:
    return [attribute.g] if attribute.type == onnx.AttributeProto.GRAPH else list(attribute.graphs)


def _fed_noise(k: int, like: str, out: str, mean: float, scale: float, graph: onnx.GraphProto) -> list[onnx.NodeProto]:
    """The nodes that give ``out`` the first elements of input K, shaped as ``like``."""
    noise, p = NOISE_INPUT.format(k), f"/breather/noise_{k}/"
    graph.input.append(helper.make_tensor_value_info(noise, TensorProto.FLOAT, [f"breather_noise_{k}_length"]))
    graph.initializer.append(helper.make_tensor(p + "zero", TensorProto.INT64, [1], [0]))
    counted = NOISE_COUNT.format(k)
    graph.output.append(helper.make_tensor_value_info(counted, TensorProto.INT64, [1]))
    shaped = out if (mean, scale) == (0.0, 1.0) else p + "standard"
    nodes = [
        helper.make_node("Shape", [like], [p + "shape"]),
        helper.make_node("ReduceProd", [p + "shape"], [counted], keepdims=1),
        helper.make_node("Slice", [noise, p + "zero", counted], [p + "sliced"]),
        # A short input is padded with zeros, so that the Reshape never fails: the count says.
        helper.make_node("Shape", [noise], [p + "given"]),
        helper.make_node("Sub", [counted, p + "given"], [p + "short"]),
        helper.make_node("Max", [p + "short", p + "zero"], [p + "missing"]),
        helper.make_node("Concat", [p + "zero", p + "missing"], [p + "pads"], axis=0),
        helper.make_node("Pad", [p + "sliced", p + "pads"], [p + "padded"]),
        helper.make_node("Reshape", [p + "padded", p + "shape"], [shaped]),
    ]
    if shaped != out:
        graph.initializer.extend([helper.make_tensor(p + "scale", TensorProto.FLOAT, [], [scale]),
                                  helper.make_tensor(p + "mean", TensorProto.FLOAT, [], [mean])])
        nodes += [helper.make_node("Mul", [shaped, p + "scale"], [p + "scaled"]),
                  helper.make_node("Add", [p + "scaled", p + "mean"], [out])]
    return nodes


@dataclass(frozen=True)
class NoiseInput:
    """How many values input K takes: ``per_id`` a phoneme id, or ``per_frame`` a frame."""

    per_id: int = 0
    per_frame: int = 0

    def capacity(self, sample_rate: int, hop: int) -> int:
        if self.per_id:
            return self.per_id * MAX_PHONEME_IDS
        return self.per_frame * math.ceil(NOISE_SECONDS * sample_rate / hop)


@dataclass
class SeededVoice(PiperVoice):
    """A PiperVoice on a rewritten graph: its noise comes from ``rng``, set before each render."""

    noise_inputs: tuple[NoiseInput, ...] = ()
    capacities: tuple[int, ...] = ()
    rng: np.random.Generator | None = None
    checking: bool = True  # refuse a run that needed more noise than it was given (not in the probe)
    noise_counts: list[int] = field(default_factory=list)  # what the last run took, input by input
    has_durations: bool = False  # the graph outputs DURATIONS_OUTPUT
    frames: list[int] | None = None  # the last run's frames of each phoneme id (None: not known)

    def phoneme_ids_to_audio(self, phoneme_ids: list[int], syn_config: SynthesisConfig | None = None,
                             include_alignments: bool = False) -> Any:
        """Piper's own, with the noise inputs fed (no alignments: the graph has none)."""
        syn = syn_config or SynthesisConfig()
        scales = np.array([self.config.noise_scale if syn.noise_scale is None else syn.noise_scale,
                           self.config.length_scale if syn.length_scale is None else syn.length_scale,
                           self.config.noise_w_scale if syn.noise_w_scale is None else syn.noise_w_scale],
                          dtype=np.float32)
        feeds: dict[str, Any] = {"input": np.array([phoneme_ids], dtype=np.int64),
                                 "input_lengths": np.array([len(phoneme_ids)], dtype=np.int64), "scales": scales}
        if self.config.num_speakers > 1:
            speaker = self.config.default_speaker_id if syn.speaker_id is None else syn.speaker_id
            feeds["sid"] = np.array([speaker], dtype=np.int64)
        rng = self.rng if self.rng is not None else np.random.default_rng(0)
        for k, capacity in enumerate(self.capacities):
            feeds[NOISE_INPUT.format(k)] = rng.standard_normal(capacity, dtype=np.float32)
        outputs = self.session.run(None, feeds)
        self.noise_counts = [int(np.asarray(outputs[i]).reshape(-1)[0]) for i in range(1, 1 + len(self.capacities))]
        self.frames = None
        if self.has_durations:
            self.frames = [int(f) for f in np.rint(np.asarray(outputs[-1], dtype=np.float64).reshape(-1))]
        for needed, capacity in zip(self.noise_counts, self.capacities, strict=True):
            if self.checking and needed > capacity:
                raise TTSError(f"a sentence of {len(phoneme_ids)} phoneme ids is longer than the "
                               f"{NOISE_SECONDS:g} s of speech Piper's noise is drawn for: split it")
        return np.asarray(outputs[0]).squeeze()


def load_voice(model_path: Path) -> SeededVoice:
    """A voice's model, rewritten and checked, on a one-thread session; TTSRequestError naming
    the file when it is missing, unreadable or not a Piper voice."""
    config = piper_voices.read_config(model_path)
    try:
        piper_config = PiperConfig.from_dict(config)
    except (KeyError, TypeError, ValueError) as error:
        raise TTSRequestError(f"Piper voice config {piper_voices.config_path(model_path)} is not a Piper "
                              f"config: {_one_line(error)}") from None
    graph = _rewritten_graph(model_path)
    try:
        session = onnxruntime.InferenceSession(graph, sess_options=session_options(),
                                               providers=["CPUExecutionProvider"])
    except Exception as error:  # noqa: BLE001 - onnxruntime's errors have no common base
        if isinstance(graph, str):
            with contextlib.suppress(OSError):
                os.remove(graph)  # a graph that cannot run is not kept
        raise TTSRequestError(f"Piper voice {model_path}: its graph cannot run: {_one_line(error)}") from None
    inputs = {i.name for i in session.get_inputs()}
    noises = next(k for k in range(len(inputs) + 1) if NOISE_INPUT.format(k) not in inputs)
    durations = DURATIONS_OUTPUT in {o.name for o in session.get_outputs()}
    voice = SeededVoice(session=session, config=piper_config, has_durations=durations)
    if not durations:
        log.warning("Piper voice %s: its graph has no phoneme durations (no Ceil node read by CumSum): "
                    "its renders have no mouth track", model_path)
    try:
        voice.noise_inputs = _probe(voice, noises)
    except TTSRequestError:
        raise
    except Exception as error:  # noqa: BLE001
        raise TTSRequestError(f"Piper voice {model_path}: a test sentence failed: {_one_line(error)}") from None
    voice.capacities = tuple(n.capacity(piper_config.sample_rate, piper_config.hop_length) for n in voice.noise_inputs)
    return voice


def rewritten_path(model_path: Path) -> Path:
    """Where the rewritten graph of a voice file is kept: named by the file's path, and tagged by
    what the graph is made from (its size and time, its config's, REWRITE_VERSION, onnx's version)."""
    stats = [model_path.stat(), piper_voices.config_path(model_path).stat()]
    made_from = [REWRITE_VERSION, onnx.__version__, *[[s.st_size, s.st_mtime_ns] for s in stats]]
    place = hashlib.sha256(str(model_path.resolve()).encode()).hexdigest()[:16]
    tag = hashlib.sha256(json.dumps(made_from).encode()).hexdigest()[:16]
    return Path(platformdirs.user_cache_dir("breather")) / "piper-graphs" / f"{place}-{tag}.onnx"


def _rewritten_graph(model_path: Path) -> str | bytes:
    """The voice's graph as Breather runs it (rewrite_noise, add_durations_output): the path of the
    kept file, made now if it is not there; the graph itself when it cannot be kept."""
    try:
        kept = rewritten_path(model_path)
        if kept.is_file():
            return str(kept)
    except OSError as error:
        raise TTSRequestError(f"Piper voice {model_path} cannot be read: {error.strerror or error}") from None
    try:
        model = onnx.load(str(model_path))
    except Exception as error:  # noqa: BLE001 - protobuf's and onnx's errors vary: all mean the same
        raise TTSRequestError(f"Piper voice {model_path} is not an ONNX model: {_one_line(error)}") from None
    inputs = [i.name for i in model.graph.input]
    missing = [name for name in REQUIRED_INPUTS if name not in inputs]
    if missing:
        raise TTSRequestError(f"Piper voice {model_path}: its graph has no input {', '.join(missing)} "
                              f"(it has {', '.join(inputs) or 'none'}): not a Piper voice")
    try:
        rewrite_noise(model)
        add_durations_output(model)
    except Exception as error:  # noqa: BLE001 - onnx's errors have no common base
        raise TTSRequestError(f"Piper voice {model_path}: its graph cannot run: {_one_line(error)}") from None
    graph: str | bytes
    temporary = kept.with_name(f".{kept.name}.{os.getpid()}.tmp")
    try:
        kept.parent.mkdir(parents=True, exist_ok=True)
        for older in kept.parent.glob(f"{kept.name.split('-')[0]}-*.onnx"):
            if older != kept:
                older.unlink(missing_ok=True)  # made from an earlier state of the same file
        onnx.save(model, str(temporary))
        os.replace(temporary, kept)
        graph = str(kept)
    except OSError as error:
        log.warning("cannot keep the rewritten graph of %s in %s (%s): it is rewritten at every load",
                    model_path, kept.parent, error.strerror or error)
        with contextlib.suppress(OSError):
            os.remove(temporary)
        graph = model.SerializeToString()
    del model
    _give_back_memory()
    return graph


def _give_back_memory() -> None:
    """Return the freed model proto and its bytes (some 130 MB) to the system: glibc keeps them."""
    gc.collect()
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def _probe(voice: SeededVoice, noises: int) -> tuple[NoiseInput, ...]:
    """Say a short sentence with one value of noise each, and learn from the counts how much
    noise each input takes: so many values a phoneme id, or so many a frame."""
    sentences = [s for s in voice.phonemize(PROBE_TEXT) if s]
    ids = voice.phonemes_to_ids(sentences[0]) if sentences else list(range(1, min(voice.config.num_symbols, 20)))
    voice.capacities, voice.checking = (1,) * noises, False
    voice.rng = np.random.default_rng(0)
    try:
        audio = voice.phoneme_ids_to_audio(ids)
    finally:
        voice.checking = True
    hop = voice.config.hop_length
    frames, rest = divmod(int(np.asarray(audio).size), hop)
    found = []
    for needed in voice.noise_counts:
        if needed % len(ids) == 0 and needed // len(ids) <= MAX_VALUES_PER_ID:
            found.append(NoiseInput(per_id=needed // len(ids)))
        elif frames and not rest and needed % frames == 0:
            found.append(NoiseInput(per_frame=needed // frames))
        else:
            raise TTSRequestError("its graph draws noise of a shape Breather does not know "
                                  f"({needed} values for {len(ids)} phoneme ids and {frames} frames)")
    voice.rng = None
    return tuple(found)


class PiperEngine:
    """Piper's voices, each loaded at its first use and kept (by its file, so a file replaced
    under the same name is loaded anew)."""

    def __init__(self) -> None:
        self._loaded: dict[tuple[str, int, int], SeededVoice] = {}

    def voices(self) -> list[Voice]:
        return piper_voices.list_voices()

    def resolve_voice(self, requested: str) -> str:
        """The id, once its voice is loaded: a bad voice file is refused before anything is said."""
        piper_voices.resolve(requested)
        self.load(requested)
        return requested

    def load(self, voice_id: str) -> SeededVoice:
        model = piper_voices.find_voice(voice_id)
        try:
            info = model.stat()
        except OSError as error:
            raise TTSRequestError(f"Piper voice {model} cannot be read: {error.strerror or error}") from None
        key = (str(model.resolve()), info.st_size, info.st_mtime_ns)
        voice = self._loaded.get(key)
        if voice is None:
            for old in [k for k in self._loaded if k[0] == key[0]]:
                del self._loaded[old]
            voice = self._loaded[key] = load_voice(model)
        return voice

    def render(self, text: str, path: str, rate: float, volume: float, voice: str, seed: int = 0) -> Phones | None:
        """Write the WAV; its phones, or None when the voice's graph gives no durations."""
        loaded = self.load(voice)
        # espeak-ng's rate is words per minute and its default, DEFAULT_RATE, is prosodyRate 1;
        # Piper's length scale multiplies every duration. So the voice's own pace (its config's
        # length scale) is the default rate, and a rate r speaks r / DEFAULT_RATE as fast: the
        # request's rate keeps its meaning, whichever engine speaks.
        length_scale = loaded.config.length_scale * DEFAULT_RATE / rate
        loaded.rng = np.random.default_rng(piper_voices.noise_seed(seed, text, length_scale, voice))
        chunks: list[bytes] = []
        phones: Phones | None = [] if loaded.has_durations else None
        hop, sample_rate = loaded.config.hop_length, loaded.config.sample_rate
        try:
            # The voice's default noise scales (None): its expressiveness, from the seeded noise.
            for chunk in loaded.synthesize(text, SynthesisConfig(length_scale=length_scale, volume=volume)):
                offset = sum(len(c) for c in chunks) // SAMPLE_BYTES
                audio = chunk.audio_int16_bytes
                chunks.append(audio)
                if phones is None:
                    continue
                # loaded.frames are this chunk's: the generator runs the graph just before it yields.
                frames = loaded.frames
                said = None if frames is None else sentence_phones(
                    chunk.phoneme_ids, frames, loaded.config.phoneme_id_map, hop, sample_rate, offset)
                if frames is None or said is None or sum(frames) * hop != len(audio) // SAMPLE_BYTES:
                    log.warning("Piper's phoneme durations do not match its sound: this render has no mouth track")
                    phones = None
                    continue
                phones.extend(said)
        finally:
            loaded.rng = None
        samples = np.frombuffer(b"".join(chunks), dtype=np.int16).copy()
        voiced = np.flatnonzero(np.abs(samples.astype(np.int32)) >= 32768 * 10 ** (THRESHOLD_DB / 20))
        if voiced.size:
            samples[voiced[-1] + 1 + round(TAIL_SECONDS * loaded.config.sample_rate):] = 0
        with wave.open(path, "wb") as out:
            out.setnchannels(1)
            out.setsampwidth(SAMPLE_BYTES)
            out.setframerate(loaded.config.sample_rate)
            out.writeframes(samples.tobytes())
        return phones


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())[:300]
