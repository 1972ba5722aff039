#!/usr/bin/env bash
# every bad input of bipedlab-resident: exit status 2 and one line naming what is wrong
set -u
BIN="$1"; RES="$2"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
fails=0
expect() {  # expect NAME EXPECTED-SUBSTRING ARGS...
  local name="$1" want="$2"; shift 2
  "$BIN" "$@" >"$TMP/out" 2>"$TMP/err"; local rc=$?
  local lines; lines=$(wc -l <"$TMP/err")
  if [ $rc -ne 2 ] || [ "$lines" -ne 1 ] || ! grep -qF -- "$want" "$TMP/err"; then
    echo "FAIL $name: rc=$rc, $lines stderr lines, wanted '$want':"; cat "$TMP/err"; fails=$((fails+1))
  else
    echo "ok   $name: $(cat "$TMP/err")"
  fi
}
sed 's/"L3": 74.9, //' "$RES/robot/bioloid.json" >"$TMP/no_l3.json"
sed 's/"id": 17,/"id": "x",/' "$RES/robot/bioloid.json" >"$TMP/bad_id.json"
printf '<mujoco><worldbody><body name="torso"/></worldbody></mujoco>' >"$TMP/empty.xml"
expect missing_link "no_l3.json: links_mm.L3: missing field" --describe --robot "$TMP/no_l3.json"
expect bad_id "bad_id.json: joints[17].id: expected an integer, got string" --describe --robot "$TMP/bad_id.json"
expect no_file "/nonexistent.json: cannot open file" --describe --robot /nonexistent.json
expect bad_model "empty.xml: joint 'l_shoulder_pitch' is missing" --describe --model "$TMP/empty.xml"
expect unknown_option "unknown option --speed" --describe --speed 3
expect missing_value "--robot: missing value" --describe --robot
# a good run still works, and --json prints the report as the last line
"$BIN" --describe --json --report "$TMP/r.json" >"$TMP/out" 2>/dev/null || { echo "FAIL good run"; fails=$((fails+1)); }
tail -1 "$TMP/out" | grep -q '"robot_hash"' || { echo "FAIL --json last line"; fails=$((fails+1)); }
grep -q '"robot_hash"' "$TMP/r.json" || { echo "FAIL --report file"; fails=$((fails+1)); }
exit $fails
