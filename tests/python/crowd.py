"""A crowd of live characters on one server, mirrored to this process: for the crowd's test
(test_crowd_e2e.py) and benchmark (tests/bench_crowd.py).

`run_crowd` runs tests/e2e/crowd.scd (sclang, a private scsynth or supernova on JACK, the
real sidecar): one character per text, all speaking at once, each mirrored at 60 Hz to one
socket here. The receiving thread only stores each datagram and reads the CPU time sclang
and the server have used so far when sclang says it starts and stops speaking; the
datagrams are read (python-osc, `timed_messages`) after the run, so that reading them
keeps no datagram waiting. `CrowdRun` then says, per character, what this independent
receiver saw (frame counters and their gaps, state events, the words of the group events)
and what sclang printed (its counts, the server's CPU, the sidecar's reply times).
"""

from __future__ import annotations

import re
import socket
import tempfile
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from processes import cpu_seconds
from sclang import ROOT, start_sclang

from breather.clients.mirror import timed_messages
from breather.offline.takes import free_port
from breather.protocol import DEFAULT_FRAME_RATE

RATE = DEFAULT_FRAME_RATE  # frames a second, the mirror's default
RECEIVE_BUFFER = 32 * 1024 * 1024  # 128 characters' frames for a second or more, should this thread stall


def crowd_texts(count: int, words: int) -> list[str]:
    """`count` different texts of `words` words each, from the test prose."""
    prose = (Path(__file__).parent / "data" / "prose.txt").read_text().split()
    step = max(1, (len(prose) - words) // max(1, count))
    return [" ".join((prose * 2)[i * step:i * step + words]) for i in range(count)]


def udp_drops(port: int) -> int:
    """Datagrams the kernel dropped for the UDP socket bound to `port` (its receive buffer was
    full), from /proc/net/udp; -1 when no such socket is open."""
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if int(fields[1].rsplit(":", 1)[1], 16) == port:
            return int(fields[-1])
    return -1


@dataclass
class Character:
    counters: list[int] = field(default_factory=list)
    states: list[str] = field(default_factory=list)
    spoken: list[str] = field(default_factory=list)
    untagged: int = 0  # frames outside a time-tagged bundle

    @property
    def lost(self) -> int:
        """Frames missing between the first and the last counter received."""
        if not self.counters:
            return 0
        return max(self.counters) - min(self.counters) + 1 - len(set(self.counters))


@dataclass
class CrowdRun:
    texts: list[str]
    output: str
    characters: dict[str, Character]
    seconds: float  # from the first say until all were idle again, as sclang measured it
    sclang_cpu: float  # CPU seconds sclang used over those seconds
    server_cpu: float  # and the server process
    received: int  # datagrams (frames and events, one a bundle) this client received over them
    counts: dict[str, dict[str, int]]  # sclang's own per character: groups, holds, late, frames
    sclang_drops: int  # datagrams dropped at sclang's UDP socket from its start until all were idle
    protocol: str  # how the server and sclang talk: udp, or tcp (Breather.prepareOptions)

    def line(self, name: str) -> re.Match[str] | None:
        return re.search(rf"^CROWD {name} (.*)$", self.output, re.MULTILINE)

    def figure(self, name: str, key: str) -> float:
        """A figure sclang printed, e.g. figure("CPU", "peak"); -1 when it did not."""
        found = self.line(name)
        match = found and re.search(rf"\b{key} (\S+)", found.group(1))
        return float(match.group(1)) if match else -1.0

    @property
    def frames_lost(self) -> int:
        return sum(c.lost for c in self.characters.values())

    @property
    def holds(self) -> int:
        """Holds, as the state events said."""
        return sum(c.states.count("hold") for c in self.characters.values())

    @property
    def late_groups(self) -> int:
        return sum(c["late"] for c in self.counts.values())

    def misspoken(self) -> list[str]:
        """The characters whose group events do not give their text's words, each once, in order."""
        return [name for i, text in enumerate(self.texts)
                if " ".join(self.characters.get(name := f"c{i}", Character()).spoken).split() != text.split()]


def run_crowd(texts: list[str], program: str = "scsynth", spread: float = 2.0, lead: float = 2.0,
              limit: float = 120, timeout: float = 300, cold: bool = True, voice: str = "en-us") -> CrowdRun:
    """Run the crowd (one character a text) and return what came of it. `cold`: the sidecar
    starts with an empty render cache of its own, so that every group is synthesized. `voice`:
    espeak-ng's by default, where a crowd's throughput is the point."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    work = tempfile.TemporaryDirectory()
    texts_file = Path(work.name) / "texts.txt"
    texts_file.write_text("\n".join(texts) + "\n")
    env = {"BREATHER_SERVER_PORT": str(free_port()), "BREATHER_SIDECAR_PORT": str(free_port()),
           "BREATHER_CLIENT_PORT": str(sock.getsockname()[1]), "BREATHER_TEXTS_FILE": str(texts_file),
           "BREATHER_SERVER_PROGRAM": program, "BREATHER_SPREAD": str(spread), "BREATHER_LEAD": str(lead),
           "BREATHER_LIMIT": str(limit), "BREATHER_VOICE": voice}
    if cold:
        env["BREATHER_SIDECAR_CACHE"] = str(Path(work.name) / "cache")
    proc, tmp = start_sclang(ROOT / "tests" / "e2e" / "crowd.scd", env)
    lines: list[str] = []
    marks: dict[str, tuple[float, float, int]] = {}
    pids: list[int] = []
    datagrams: list[bytes] = []
    drops: list[int] = []

    def read_output() -> None:
        assert proc.stdout is not None
        for text in proc.stdout:
            lines.append(text)
            if found := re.match(r"CROWD READY \d+ sclang (\d+) server (\d+) .* lang (\d+)", text):
                pids.extend(int(p) for p in found.groups())
            elif pids and text.startswith(("CROWD SPEAKING", "CROWD DONE")):
                marks[text.split()[1]] = (cpu_seconds(pids[0]), cpu_seconds(pids[1]), len(datagrams))
                drops.append(udp_drops(pids[2]))

    reader = threading.Thread(target=read_output, daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            try:
                datagrams.append(sock.recv(65536))
            except TimeoutError:
                continue
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        reader.join(5)
        sock.close()
        tmp.cleanup()
        work.cleanup()
    output = "".join(lines)
    characters: dict[str, Character] = defaultdict(Character)
    for data in datagrams:
        for tag, m in timed_messages(data):
            parts = m.address.split("/")  # /breather/<name>/<what>
            if len(parts) != 4:
                continue
            character = characters[parts[2]]
            if parts[3] == "frame":
                character.counters.append(int(m.params[0]))
                character.untagged += tag is None
            elif parts[3] == "state":
                character.states.append(str(m.params[0]))
            elif parts[3] == "group":
                character.spoken.append(str(m.params[3]))
    counts = {found.group(1): {k: int(v) for k, v in re.findall(r"(\w+) (\d+)", found.group(2))}
              for found in re.finditer(r"^CROWD CHARACTER (\S+) (.*)$", output, re.MULTILINE)}
    done = re.search(r"^CROWD DONE (\S+) s", output, re.MULTILINE)
    spent = [marks[k] for k in ("SPEAKING", "DONE")] if len(marks) == 2 else [(0.0, 0.0, 0), (0.0, 0.0, 0)]
    protocol = re.search(r"^CROWD READY .* lang \d+ (\w+)", output, re.MULTILINE)
    return CrowdRun(texts, output, dict(characters), float(done.group(1)) if done else -1.0,
                    spent[1][0] - spent[0][0], spent[1][1] - spent[0][1], spent[1][2] - spent[0][2], counts,
                    drops[-1] if drops else -1, protocol.group(1) if protocol else "?")
