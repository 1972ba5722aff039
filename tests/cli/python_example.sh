#!/usr/bin/env bash
# the Python example against a resident on the sim: it authenticates, prints joint angles and
# has its mode command acknowledged — plain on loopback, and over TLS 1.3 with the key's PSK
# (a resident with --tls on, the example with --tls)
set -u
RESIDENT="$1"; PYDIR="$2"; EXAMPLE="$3"
TMP="$(mktemp -d)"; TPID=""; IPID=""
trap 'kill $PID $TPID $IPID 2>/dev/null; wait $PID $TPID $IPID 2>/dev/null; rm -rf "$TMP"' EXIT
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
# over TLS: the same session, and a wrong key refused at the handshake
"$RESIDENT" --port 0 --port-file "$TMP/tport" --key "$TMP/key" --duration 60 --quiet --tls on &
TPID=$!
for _ in $(seq 100); do [ -s "$TMP/tport" ] && break; sleep 0.05; done
[ -s "$TMP/tport" ] || { echo "TLS resident did not start"; exit 1; }
PYTHONPATH="$PYDIR" /usr/bin/python3 "$EXAMPLE" --port "$(cat "$TMP/tport")" --key "$TMP/key" \
  --frames 10 --mode stand --tls >"$TMP/tout" 2>&1 || { cat "$TMP/tout"; echo "TLS session failed"; exit 1; }
grep -q "mode stand acknowledged" "$TMP/tout" || { cat "$TMP/tout"; exit 1; }
[ "$(grep -c 'knees=' "$TMP/tout")" -eq 10 ] || { cat "$TMP/tout"; exit 1; }
if PYTHONPATH="$PYDIR" /usr/bin/python3 "$EXAMPLE" --port "$(cat "$TMP/tport")" --key "$TMP/bad" --frames 1 --tls >"$TMP/tout2" 2>&1; then
  echo "a wrong key was accepted over TLS"; exit 1
fi
grep -q "TLS connection closed" "$TMP/tout2" || { cat "$TMP/tout2"; exit 1; }
# --insecure: plain everywhere, and said on every connection
"$RESIDENT" --port 0 --port-file "$TMP/iport" --key "$TMP/key" --duration 60 --insecure 2>"$TMP/ierr" &
IPID=$!
for _ in $(seq 100); do [ -s "$TMP/iport" ] && break; sleep 0.05; done
for _ in 1 2; do
  PYTHONPATH="$PYDIR" /usr/bin/python3 "$EXAMPLE" --port "$(cat "$TMP/iport")" --key "$TMP/key" \
    --frames 1 >/dev/null 2>&1 || { echo "insecure session failed"; exit 1; }
done
[ "$(grep -c 'INSECURE: plain connection from 127.0.0.1' "$TMP/ierr")" -eq 2 ] || { cat "$TMP/ierr"; echo "--insecure not said on every connection"; exit 1; }
echo "python example: plain and TLS sessions, wrong keys refused, --insecure said on every connection"
