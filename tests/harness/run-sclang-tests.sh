#!/usr/bin/env bash
# Runs every Test* UnitTest class under tests/ignore/sc against the class library in sc/.
# (sclang never compiles a folder named `ignore` that it meets: a quark installed from a clone
# of the whole repository leaves the tests out. Here the folder is named outright.)
#
# sclang gets a language configuration made for this run (the class library from sc/,
# the tests from tests/ignore/sc), so nothing is installed into the user's SuperCollider
# configuration. The run prints "N passed, M failed" and exits non-zero when a test failed
# or errored, when the class library did not compile, or when the run timed out.
# Usage: run-sclang-tests.sh [TestClass ...]   (default: all of them)
# BREATHER_TEST_METHODS="test_a test_b" runs only those methods of the classes named.
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
limit=${BREATHER_SCLANG_TIMEOUT:-900}
work=$(mktemp -d "${TMPDIR:-/tmp}/breather-sclang.XXXXXX")
trap 'kill "${sclang_pid:-}" 2>/dev/null; rm -rf "$work"' EXIT

cat > "$work/sclang_conf.yaml" <<YAML
includePaths:
    - $root/sc
    - $root/tests/ignore/sc
excludePaths: []
postInlineWarnings: false
YAML

export QT_QPA_PLATFORM=offscreen
[ "$(id -u)" = 0 ] && export QTWEBENGINE_DISABLE_SANDBOX=1
export BREATHER_ROOT="$root" BREATHER_TESTS_DIR="$root/tests/ignore/sc" BREATHER_TEST_CLASSES="$*"
export BREATHER_PYTHON="${BREATHER_PYTHON:-$root/.venv/bin/python}"

# sclang stays up after a failed compile instead of exiting, so its output is watched.
timeout --kill-after=10 "$limit" sclang -l "$work/sclang_conf.yaml" "$root/tests/harness/run-tests.scd" \
    < /dev/null > "$work/log" 2>&1 &
sclang_pid=$!
tail -n +1 -f --pid="$sclang_pid" "$work/log" &
tail_pid=$!
compile_failed=""
while kill -0 "$sclang_pid" 2>/dev/null; do
    if grep -q "Library has not been compiled successfully" "$work/log"; then
        compile_failed=1
        kill "$sclang_pid" 2>/dev/null
        break
    fi
    sleep 0.2
done
wait "$sclang_pid"
status=$?
wait "$tail_pid" 2>/dev/null
if [ -n "$compile_failed" ]; then
    echo "sclang tests: the class library did not compile"
    echo "sclang: 0 passed, 1 failed"
    exit 3
fi
if [ "$status" = 124 ] || [ "$status" = 137 ]; then
    echo "sclang tests: timed out after ${limit}s"
    echo "sclang: 0 passed, 1 failed"
    exit 1
fi
closing=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$work/log" | tail -n 1)
if [ -z "$closing" ]; then
    echo "sclang tests: the runner ended without a result"
    closing="0 passed, 1 failed"
    [ "$status" = 0 ] && status=1
fi
echo "sclang: $closing"
exit "$status"
