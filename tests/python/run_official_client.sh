#!/usr/bin/env bash
# Runs Mecademic's official Python client (mecademicpy) against the endoctl Meca500 simulator on a
# free loopback port. Exits with the client script's status.
set -euo pipefail
cd "$(dirname "$0")/../.."

MECADEMICPY_VERSION="3.0.3"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
VENV="${MECADEMICPY_VENV:-$CARGO_TARGET_DIR/mecademicpy-${MECADEMICPY_VERSION}-venv}"

# 1. A venv with the pinned client.
if ! "$VENV/bin/python" -c "import mecademicpy" >/dev/null 2>&1; then
    rm -rf "$VENV"
    if ! python3 -m venv "$VENV" >/dev/null 2>&1; then
        echo "python3 -m venv failed: installing python3-venv"
        rm -rf "$VENV"
        apt-get update && apt-get install -y python3-venv
        python3 -m venv "$VENV"
    fi
    "$VENV/bin/pip" install --quiet "mecademicpy==${MECADEMICPY_VERSION}"
fi
"$VENV/bin/python" -c "import importlib.metadata as m; print('mecademicpy', m.version('mecademicpy'))"

# 2. The simulator on a free loopback port (it binds port 0 and prints its address).
cargo build --release --example meca500_sim
SIM_OUT="$(mktemp)"
SIM_LOG="$(mktemp)"
SIM_PID=""
cleanup() {
    if [ -n "$SIM_PID" ]; then
        kill "$SIM_PID" 2>/dev/null || true
        wait "$SIM_PID" 2>/dev/null || true
    fi
    if [ "${KEEP_SIM_LOG:-0}" = 1 ] || [ "${STATUS:-1}" != 0 ]; then
        echo "-- simulator log (last 60 lines)"
        tail -n 60 "$SIM_LOG" || true
    fi
    rm -f "$SIM_OUT" "$SIM_LOG"
}
trap cleanup EXIT
"$CARGO_TARGET_DIR/release/examples/meca500_sim" --bind 127.0.0.1:0 --max-seconds 120 \
    >"$SIM_OUT" 2>"$SIM_LOG" &
SIM_PID=$!

ADDR=""
for _ in $(seq 1 100); do
    ADDR="$(sed -n 's/^listening on //p' "$SIM_OUT" | head -n 1)"
    [ -n "$ADDR" ] && break
    kill -0 "$SIM_PID" 2>/dev/null || break
    sleep 0.1
done
if [ -z "$ADDR" ]; then
    echo "the simulator did not start"
    exit 1
fi
echo "simulator on $ADDR"

# 3. The official client, bounded by its own watchdog and by timeout(1).
STATUS=0
timeout 90 "$VENV/bin/python" tests/python/official_client.py "$ADDR" || STATUS=$?
echo "official client exit status: $STATUS"
exit "$STATUS"
