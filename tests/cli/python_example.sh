#!/usr/bin/env bash
# the Python example against a resident on the sim: it authenticates, prints joint angles and
# has its mode command acknowledged
set -u
RESIDENT="$1"; PYDIR="$2"; EXAMPLE="$3"
TMP="$(mktemp -d)"; trap 'kill $PID 2>/dev/null; wait $PID 2>/dev/null; rm -rf "$TMP"' EXIT
printf '%064x\n' 0 | tr '0' 'c' >"$TMP/key"; chmod 600 "$TMP/key"
"$RESIDENT" --port 0 --port-file "$TMP/port" --key "$TMP/key" --duration 60 --quiet &
PID=$!
for _ in $(seq 100); do [ -s "$TMP/port" ] && break; sleep 0.05; done
[ -s "$TMP/port" ] || { echo "resident did not start"; exit 1; }
PYTHONPATH="$PYDIR" /usr/bin/python3 "$EXAMPLE" --port "$(cat "$TMP/port")" --key "$TMP/key" \
  --frames 10 --mode stand >"$TMP/out" 2>&1
rc=$?
cat "$TMP/out"
[ $rc -eq 0 ] || exit 1
grep -q "mode stand acknowledged" "$TMP/out" || exit 1
[ "$(grep -c 'knees=' "$TMP/out")" -eq 10 ] || exit 1
# the wrong key is refused
printf '%064x\n' 0 | tr '0' 'd' >"$TMP/bad"; chmod 600 "$TMP/bad"
if PYTHONPATH="$PYDIR" /usr/bin/python3 "$EXAMPLE" --port "$(cat "$TMP/port")" --key "$TMP/bad" --frames 1 >"$TMP/out2" 2>&1; then
  echo "a wrong key was accepted"; exit 1
fi
grep -q "authentication failed" "$TMP/out2" || { cat "$TMP/out2"; exit 1; }
