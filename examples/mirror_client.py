"""A minimal animation client: shows what a Breather mirrors to it, each frame at its time tag.

Run it, then in sclang: b.addClient(NetAddr("127.0.0.1", 9000)).
    .venv/bin/python examples/mirror_client.py [PORT] [DELAY_MS]
Each frame is /breather/<name>/frame counter time lung thorax abdomen neck nostril mouth state,
in a bundle time-tagged with when it is heard; events come ahead of their tags. This client
keeps every message until its tag (plus DELAY_MS, the presentation delay: python/MIRROR.md),
then applies it, and draws the latest frame of each character four times a second.
"""

import heapq
import itertools
import socket
import sys
import time

from breather.clients.mirror import Received, read_datagram


def main() -> None:
    port = int(sys.argv[1]) if len(sys.argv) > 1 else 9000
    delay = float(sys.argv[2]) / 1000 if len(sys.argv) > 2 else 0.0
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(0.005)
    print(f"listening on 127.0.0.1:{port}, showing each message {delay * 1000:.0f} ms after its time tag")
    waiting: list = []  # (when to apply, order, record)
    order = itertools.count()
    latest: dict[str, Received] = {}
    next_draw = time.time()
    while True:
        try:
            data, _ = sock.recvfrom(65536)
            records, _ = read_datagram(data)
            for r in records:
                heapq.heappush(waiting, (r.when + delay, next(order), r))
        except TimeoutError:
            pass
        now = time.time()
        while waiting and waiting[0][0] <= now:
            _, _, r = heapq.heappop(waiting)
            if r.kind == "frame":
                latest[r.name] = r
            else:
                print(r.kind, r.name, r.fields)
        if now >= next_draw:
            next_draw = now + 0.25
            for name, f in latest.items():
                v = f.fields
                print(f"{name} {v['counter']:6d} {v['time']:8.2f}s {v['state']:12s} lung {v['lung']:.3f} "
                      + "#" * int(v["lung"] * 100))


if __name__ == "__main__":
    main()
