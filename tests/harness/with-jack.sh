#!/usr/bin/env bash
# Runs a command with a JACK server available. When none answers (no sound card, no
# PipeWire or JACK session), it starts JACK's dummy driver for the command and stops it
# afterwards, by its own process id. The command's exit status is passed on.
set -u
started=""
if ! timeout 5 jack_lsp >/dev/null 2>&1; then
    log=$(mktemp "${TMPDIR:-/tmp}/breather-jackd.XXXXXX")
    JACK_NO_AUDIO_RESERVATION=1 jackd --no-realtime -d dummy -r 48000 -p 1024 >"$log" 2>&1 &
    started=$!
    for _ in $(seq 50); do
        timeout 2 jack_lsp >/dev/null 2>&1 && break
        sleep 0.1
    done
    if ! kill -0 "$started" 2>/dev/null; then
        echo "with-jack: jackd did not start:" >&2; cat "$log" >&2; exit 1
    fi
fi
stop() {
    if [ -n "$started" ]; then
        kill "$started" 2>/dev/null
        wait "$started" 2>/dev/null
        rm -f "$log"
    fi
}
trap stop EXIT
trap 'exit 130' INT TERM
"$@"
