#!/usr/bin/env bash
# bipedlab-resident --foxglove: Foxglove's client library receives /state and /tf at >= 90
# messages/s for 3 s while another client is stalled (tests/js/foxglove_client.mjs); the stalled
# client loses messages (counted) and the loop keeps its pace (the 8 s run ends on time)
set -u
BIN="$1"; NODE="$2"; CLIENT="$3"
TMP="$(mktemp -d)"; trap 'kill $RES 2>/dev/null; rm -rf "$TMP"' EXIT
[ -d "$(dirname "$CLIENT")/node_modules/@foxglove/ws-protocol" ] || { echo "FAIL: tests/js/node_modules is missing (./lab deps installs it)"; exit 1; }
printf '%064x\n' 0 | tr '0' 'c' >"$TMP/key"; chmod 600 "$TMP/key"
t0=$(date +%s%N)
"$BIN" --port 0 --key "$TMP/key" --foxglove 0 --foxglove-port-file "$TMP/fport" --duration 8 \
  --calibration "$TMP/cal.json" --quiet --json >"$TMP/report" 2>"$TMP/err" &
RES=$!
for _ in $(seq 100); do [ -s "$TMP/fport" ] && break; sleep 0.1; done
[ -s "$TMP/fport" ] || { cat "$TMP/err"; echo "FAIL: no Foxglove port"; exit 1; }
"$NODE" "$CLIENT" "$(cat "$TMP/fport")" || exit 1
wait $RES || { cat "$TMP/err"; echo "FAIL: the resident failed"; exit 1; }
t1=$(date +%s%N)
tail -1 "$TMP/report" | "$NODE" -e '
  const r = JSON.parse(require("fs").readFileSync(0, "utf8")); const f = r.foxglove;
  const wall = Number(process.argv[1]) / 1e9;
  if (!f || f.connections < 2) { console.log("FAIL: foxglove connections " + JSON.stringify(f)); process.exit(1); }
  if (!(f.messages_dropped > 0)) { console.log("FAIL: the stalled client lost no messages " + JSON.stringify(f)); process.exit(1); }
  if (wall > 8 + 4) { console.log("FAIL: the 8 s run took " + wall.toFixed(1) + " s"); process.exit(1); }
  console.log(`ok: ${f.messages_sent} messages sent, ${f.messages_dropped} dropped (the stalled client), ${r.control_cycles} cycles in ${wall.toFixed(1)} s wall, ${r.overruns} overruns`);
' "$((t1 - t0))"
