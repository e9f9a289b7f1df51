#!/usr/bin/env bash
# Side-by-side Mie speed comparison: microscatter vs scatrs vs miepython+numba.
#
#   benches/peers/run.sh [peers.py options, e.g. --repeats 9 --min-time 0.5]
#
# Environment: PEERS_SKIP_BUILD=1 skips `cargo build --release`; PEERS_REPEATS and
# PEERS_MIN_TIME are peers.py's defaults for --repeats and --min-time.
# Prints a Markdown table and writes it, with the raw JSON, to benches/peers/results/.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$HERE/.venv"
PY="$VENV/bin/python"
REQ="$HERE/requirements.txt"

# 1. The peers' virtual environment, reinstalled only when requirements.txt changes.
if [[ ! -x "$PY" ]]; then
    echo "run.sh: creating $VENV" >&2
    if ! python3 -m venv "$VENV"; then
        echo "run.sh: 'python3 -m venv' failed (on Debian: apt-get install python3-venv)" >&2
        exit 1
    fi
fi
STAMP="$VENV/.requirements.sha256"
REQ_SUM="$(sha256sum "$REQ" | cut -d' ' -f1)"
if [[ ! -f "$STAMP" || "$(cat "$STAMP")" != "$REQ_SUM" ]]; then
    echo "run.sh: installing $REQ into $VENV" >&2
    "$PY" -m pip install --disable-pip-version-check -q -r "$REQ"
    echo "$REQ_SUM" > "$STAMP"
fi

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

# 2. Our binary. A failed build does not stop the peers' side: our column becomes n/a.
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/microscatter"
OURS_ARGS=()
if [[ "${PEERS_SKIP_BUILD:-0}" == 1 ]]; then
    echo "run.sh: PEERS_SKIP_BUILD=1: using $BIN as it is" >&2
elif ! (cd "$ROOT" && cargo build --release); then
    echo "run.sh: 'cargo build --release' failed: the microscatter column will be n/a" >&2
    OURS_ARGS=(--ours-error "cargo build --release failed")
fi

# 3. The peers (single-threaded; peers.py sets the thread variables itself).
echo "run.sh: timing the peers" >&2
"$PY" "$HERE/peers.py" "$@" > "$TMP/peers.json"

# 4. Our side. Its own threading is left to it: its single-thread workloads are expected to
#    run serially and spheres_10k_parallel on every core.
if [[ ${#OURS_ARGS[@]} -eq 0 ]]; then
    echo "run.sh: timing microscatter: $BIN bench mie --json" >&2
    if [[ ! -x "$BIN" ]]; then
        OURS_ARGS=(--ours-error "$BIN does not exist")
    else
        rc=0
        "$BIN" bench mie --json > "$TMP/ours.json" 2> "$TMP/ours.err" || rc=$?
        if [[ $rc -ne 0 ]]; then
            err="$(tail -n 3 "$TMP/ours.err" | tr '\n' ' ' | cut -c1-300)"
            OURS_ARGS=(--ours-error "\`microscatter bench mie --json\` exited with status $rc: ${err:-no message}")
        else
            OURS_ARGS=(--ours "$TMP/ours.json")
        fi
    fi
fi
if [[ ${OURS_ARGS[0]} == --ours-error ]]; then
    echo "run.sh: NO microscatter numbers: ${OURS_ARGS[1]}" >&2
    echo "run.sh: printing the peers' table with microscatter as n/a" >&2
fi

# 5. Merge, print and save.
"$PY" "$HERE/report.py" --peers "$TMP/peers.json" "${OURS_ARGS[@]}" --out-dir "$HERE/results"
