"""Benchmark: the sidecar under a flood of group requests, over loopback.

Starts ``breather serve`` as a real process with a TTS engine that takes 1.2 s a render
(tests/python/fake_engines.py's SlowEngine), so that the pending groups fill up at once,
loads a text of many one-word groups, and for a few seconds sends group requests as fast
as it can, with a ping every 50 ms. Prints the sidecar's RSS before and after, how many
requests were refused as busy (and how many got no reply at all: dropped when the request
queue or the socket's buffer was full), and the ping round trip's median and maximum. Stops by
itself: a bounded number of requests, a bounded time.
Run: .venv/bin/python tests/bench_sidecar_load.py [SECONDS] [MAX_REQUESTS]
"""

from __future__ import annotations

import socket
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).parent / "python"
sys.path.insert(0, str(HERE))

from conftest import Sidecar  # noqa: E402
from oscclient import OscClient, expect  # noqa: E402

from breather.protocol import ErrorReply, GroupReply, GroupRequest, Ping, TextOk  # noqa: E402

PING_EVERY = 0.05  # seconds
WORDS = 20_000  # one-word groups in the text, so that no two requests ask for the same render


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def main(seconds: float = 4.0, max_requests: int = 200_000) -> None:
    words = [f"Word{n}. " for n in range(WORDS)]
    offsets = [0]
    for word in words[:-1]:
        offsets.append(offsets[-1] + len(word))
    with tempfile.TemporaryDirectory() as folder:
        car = Sidecar(Path(folder) / "renders", "--tts-engine", "fake_engines:SlowEngine", "--tts-workers", "1")
        car.start()
        client = OscClient(car.port)
        client.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        try:
            expect(TextOk, client.load_text("flood", "".join(words).encode()))
            # Warm up first: the text's index and the dictionaries are loaded by the first group.
            warm = client.request(GroupRequest, "flood", 0, 1.0, 0.0, "", "", 175.0, 1.0, "", timeout=20)
            expect(GroupReply, warm)
            pid = car.proc.pid
            rss_before = rss_kb(pid)
            arrived: dict[int, tuple[float, str]] = {}
            stop = threading.Event()

            def drain() -> None:
                while not stop.is_set():
                    reply = client.receive(0.2)
                    if reply is not None:
                        kind = ErrorReply.parse(reply).code if reply.address == ErrorReply.ADDRESS else reply.address
                        arrived[reply.params[0]] = (time.monotonic(), kind)

            receiver = threading.Thread(target=drain)
            receiver.start()
            pings: dict[int, float] = {}
            sent = 0
            started = next_ping = time.monotonic()
            while sent < max_requests and (now := time.monotonic()) - started < seconds:
                client.send_message(GroupRequest(sent + 1, 0, "flood", offsets[1 + sent % (WORDS - 1)], 1.0, 0.0,
                                                 "", "", 175.0, 1.0, "", "", 1))
                sent += 1
                if now >= next_ping:
                    ping_id = 10_000_000 + len(pings)
                    pings[ping_id] = time.monotonic()
                    client.send_message(Ping(ping_id, 0))
                    next_ping = now + PING_EVERY
            elapsed = time.monotonic() - started
            time.sleep(1.0)  # the last replies
            stop.set()
            receiver.join()
            rss_after = rss_kb(pid)
        finally:
            client.close()
            car.stop()
    busy = sum(1 for i in range(1, sent + 1) if arrived.get(i, (0, ""))[1] == "busy")
    answered = sum(1 for i in range(1, sent + 1) if i in arrived)
    latencies = sorted(arrived[i][0] - t for i, t in pings.items() if i in arrived)
    print(f"{sent} group requests in {elapsed:.1f} s ({sent / elapsed:.0f}/s): {busy} busy, "
          f"{answered - busy} other replies, {sent - answered} unanswered (dropped: the queue was full)")
    print(f"RSS before {rss_before / 1024:.1f} MB, after {rss_after / 1024:.1f} MB")
    if latencies:
        print(f"pings: {len(latencies)} of {len(pings)} answered, round trip median "
              f"{statistics.median(latencies) * 1000:.1f} ms, max {latencies[-1] * 1000:.1f} ms")
    else:
        print(f"pings: none of {len(pings)} answered")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 4.0, int(sys.argv[2]) if len(sys.argv) > 2 else 200_000)
