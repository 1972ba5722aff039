#!/usr/bin/env bash
# records 3 s of the embedded robot with the CLI, exports it to MCAP (protobuf, zstd, the
# robot's transforms) and reads it with @mcap/core's indexed reader (tests/js/check_mcap.mjs)
set -u
BIN="$1"; NODE="$2"; CHECK="$3"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
export XDG_CONFIG_HOME="$TMP/config"
[ -d "$(dirname "$CHECK")/node_modules/@mcap/core" ] || { echo "FAIL: tests/js/node_modules is missing (./lab deps installs it)"; exit 1; }
"$BIN" --headless record --out "$TMP/s.blog" --duration 3 --quiet >/dev/null || { echo "FAIL record"; exit 1; }
"$BIN" --headless log-info "$TMP/s.blog" --json >"$TMP/info.json" 2>/dev/null || { echo "FAIL log-info"; exit 1; }
"$BIN" --headless export "$TMP/s.blog" --mcap "$TMP/s.mcap" --quiet || { echo "FAIL export"; exit 1; }
"$NODE" "$CHECK" "$TMP/s.mcap" "$TMP/info.json"
