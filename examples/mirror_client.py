"""A minimal animation client: prints what a Breather mirrors to it.

Run it, then in sclang: b.addClient(NetAddr("127.0.0.1", 9000)).
    .venv/bin/python examples/mirror_client.py [PORT]
Each frame is /breather/<name>/frame counter time lung thorax abdomen neck nostril mouth state.
"""

import sys

from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer

from breather.protocol import state_label


def frame(address: str, counter: int, time: float, lung: float, thorax: float, abdomen: float,
          neck: float, nostril: float, mouth: float, state: float) -> None:
    if counter % 15 == 0:  # four lines a second
        bar = "#" * int(lung * 100)
        print(f"{address} {counter:6d} {time:8.2f}s {state_label(state):12s} lung {lung:.3f} {bar}")


def event(address: str, *args: object) -> None:
    print(address, *args)


def main() -> None:
    port = int(sys.argv[1]) if len(sys.argv) > 1 else 9000
    dispatcher = Dispatcher(strict_timing=False)
    dispatcher.map("/breather/*/frame", frame)
    dispatcher.map("/breather/*/state", event)
    dispatcher.map("/breather/*/group", event)
    print(f"listening on 127.0.0.1:{port}")
    BlockingOSCUDPServer(("127.0.0.1", port), dispatcher).serve_forever()


if __name__ == "__main__":
    main()
