#!/usr/bin/env bash
# records 2 s of the embedded robot with the CLI, exports CSV and MCAP (JSON, chunks stored
# uncompressed: Python has no zstd), and checks both with
# an independent Python reading (check_mcap.py)
set -u
BIN="$1"; PY="$2"; CHECK="$3"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
export XDG_CONFIG_HOME="$TMP/config"
"$BIN" --headless record --out "$TMP/s.blog" --duration 2 --quiet --json >"$TMP/rec.json" || { echo "FAIL record"; exit 1; }
frames=$(tail -1 "$TMP/rec.json" | "$PY" -c 'import json,sys; print(json.loads(sys.stdin.read())["frames"])')
"$BIN" --headless export "$TMP/s.blog" --csv "$TMP/s.csv" --mcap "$TMP/s.mcap" --mcap-encoding json \
  --mcap-compression none --quiet || { echo "FAIL export"; exit 1; }
"$PY" "$CHECK" "$TMP/s.mcap" "$TMP/s.csv" "$frames"
