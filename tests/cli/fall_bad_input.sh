#!/usr/bin/env bash
# falls and getup from the command line (docs/falls.md): bad input gets one line and exit
# status 2; a short run of each prints its table and its report as the last stdout line
BIN="$1"
. "$(dirname "$0")/expect.sh"
expect falls_runs "--runs: expected an integer in [1, 1000], got 0" --headless falls --runs 0
expect falls_protection "--protection: unknown value 'maybe' (expected one of: on, off, both)" --headless falls --protection maybe
expect falls_extra "falls: unexpected argument 'x'" --headless falls x
expect getup_side "--side: unknown value 'left' (expected one of: front, back, both)" --headless getup --side left
expect getup_seed "--seed" --headless getup --seed -1
expect getup_motions "getup_front.json" --headless getup --motions "$TMP/none"
mkdir -p "$TMP/m"
printf '%s' '{"format": "bipedlab-motion", "version": 1, "name": "x", "postures": [{"duration_s": 1, "joints_deg": {"l_knee": 200}}]}' >"$TMP/m/getup_front.json"
cp "$TMP/m/getup_front.json" "$TMP/m/getup_back.json"
expect getup_bad_motion "postures[0].joints_deg.l_knee: 200° is outside the joint's limits" --headless getup --motions "$TMP/m"
# a short run: the report is the last stdout line
"$BIN" --headless falls --runs 1 --protection on --quiet --json >"$TMP/out" 2>"$TMP/err" \
  || { echo "FAIL falls --runs 1:"; cat "$TMP/err"; exit 1; }
if tail -1 "$TMP/out" | python3 -c 'import json,sys; r=json.loads(sys.stdin.read()); assert r["protection_on"]["summary"]["runs"] == 1'; then
  echo "ok   falls --runs 1 --json"
else
  echo "FAIL falls --json"; cat "$TMP/out"; fails=$((fails+1))
fi
[ $fails -eq 0 ] && echo "all passed"
exit $fails
