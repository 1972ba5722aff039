#!/usr/bin/env bash
# bipedlab --headless: bad input gets one line and exit status 2; a probe of the embedded robot
# reports the shared keys
BIN="$1"
. "$(dirname "$0")/expect.sh"
printf 'abc\n' >"$TMP/shortkey"; chmod 600 "$TMP/shortkey"
printf '%064x\n' 1 >"$TMP/openkey"; chmod 644 "$TMP/openkey"
expect no_command "--headless needs a command" --headless
expect unknown_command "unknown command 'dance'" --headless dance
expect bad_address "probe: expected HOST:PORT, got 'localhost'" --headless probe localhost
expect bad_port "probe: expected HOST:PORT, got 'h:99999'" --headless probe h:99999
expect bad_seconds "--seconds: expected a number in [0.1, 86400], got -1" --headless probe --seconds -1
expect tls_bad "--tls: unknown value 'yes' (expected one of: auto, on, off)" --headless probe 127.0.0.1:1 --tls yes
expect tls_window "--tls: an option of --headless commands" --tls on
expect short_key "expected at least 32 hex digits" --headless probe --key "$TMP/shortkey"
expect open_key "readable by group or others" --headless probe --key "$TMP/openkey"
expect missing_key "/nonexistent/key: key file" --headless probe --key /nonexistent/key
# the learning commands
printf '{"format":"bipedlab-policy","version":7}' >"$TMP/oldpolicy.json"
printf '{"format":"bipedlab-ip-dataset","version":1,"state":"reduced","state_names":[],"samples":1,"time":[0],"run":[0],"x":[[0]],"u_rad":[[0]],"meta":{}}' >"$TMP/badds.json"
expect fit_no_out "fit-ip: --out DIR is required" --headless fit-ip
expect fit_bad_state "--state: unknown value 'half' (expected one of: reduced, full)" --headless fit-ip --out "$TMP/o" --state half
expect fit_bad_dataset "badds.json: state_names: expected 21 names" --headless fit-ip --out "$TMP/o" --dataset "$TMP/badds.json"
expect fit_missing_dataset "nope.json" --headless fit-ip --out "$TMP/o" --dataset "$TMP/nope.json"
expect walk_no_policy "walk: --policy FILE is required" --headless walk
expect walk_old_policy "oldpolicy.json: version: version 7 is not supported" --headless walk --policy "$TMP/oldpolicy.json"
expect walk_bad_connect "--connect: expected HOST:PORT, got 'nowhere'" --headless walk --gait-mode --connect nowhere
printf '{"estimator": "nope.json"}' >"$TMP/est-exp.json"
expect experiment_bad_estimator "est-exp.json: estimator: $TMP/nope.json: cannot open file" --headless experiment "$TMP/est-exp.json" --out "$TMP/est-out"
# --checkpoint-every: refused before anything is written
Q="$(cd "$(dirname "$0")/../../resources/experiments" && pwd)/quick.json"
expect experiment_negative_checkpoint_every "--checkpoint-every: expected a number in [0, 86400], got -1" --headless experiment "$Q" --out "$TMP/ce" --checkpoint-every -1
expect experiment_bad_checkpoint_every "--checkpoint-every: expected a number, got 'often'" --headless experiment "$Q" --out "$TMP/ce" --checkpoint-every often
expect resume_bad_checkpoint_every "--checkpoint-every: expected a number, got '5s'" --headless experiment --resume "$TMP/ce" --checkpoint-every 5s
[ ! -e "$TMP/ce" ] || { echo "FAIL checkpoint_every: $TMP/ce was created"; fails=$((fails+1)); }
# learn.tests_beside walks a simulated twin: a resident has none, refused before anything starts
printf '{"learn": {"test_every": 1, "tests_beside": true}}' >"$TMP/beside.json"
expect experiment_beside_connect "learn.tests_beside: the tests walk a simulated twin of the robot, and a resident (--connect) has none" --headless experiment "$TMP/beside.json" --out "$TMP/beside" --connect 127.0.0.1:9
[ ! -e "$TMP/beside" ] || { echo "FAIL tests_beside: $TMP/beside was created"; fails=$((fails+1)); }
# a config's estimator is the embedded robot's: with --connect one warning line says it is unused
printf '{"estimator": "%s"}' "$(cd "$(dirname "$0")/../../resources/robot" && pwd)/estimator-rolling.json" >"$TMP/est-conn.json"
"$BIN" --headless experiment "$TMP/est-conn.json" --out "$TMP/est-conn" --connect 127.0.0.1:9 >/dev/null 2>"$TMP/err"; rc=$?
if [ $rc -ne 1 ] || ! grep -q "cannot connect to the robot at 127.0.0.1:9" "$TMP/err" ||
   [ "$(grep -c "warning: the config's estimator .*estimator-rolling.json is not used" "$TMP/err")" -ne 1 ]; then
  echo "FAIL experiment_estimator_connect:"; cat "$TMP/err"; fails=$((fails+1))
else
  echo "ok   experiment_estimator_connect: $(head -1 "$TMP/err")"
fi
expect probe_estimator "--estimator: not for probe" --headless probe --estimator x.json
expect walk_estimator_connect "--estimator: only for the embedded robot" --headless walk --gait-mode --estimator x.json --connect 127.0.0.1:9
expect walk_missing_estimator "/nonexistent/est.json: cannot open file" --headless walk --gait-mode --duration 1 --estimator /nonexistent/est.json
expect record_estimator_connect "--estimator: only for the embedded robot" --headless record --out "$TMP/r.blog" --estimator x.json --connect 127.0.0.1:9
expect walk_bad_record "--record: cannot create /nonexistent/x.blog" --headless walk --gait-mode --duration 1 --record /nonexistent/x.blog
expect walk_bad_runs "--runs: expected an integer in [1, 100], got 0" --headless walk --gait-mode --runs 0
# walk --runs: the report's speed is the mean of its walks, which start from different seeds
"$BIN" --headless walk --gait-mode --duration 1 --runs 3 --json >"$TMP/w.out" 2>/dev/null || { echo "FAIL walk --runs run"; fails=$((fails+1)); }
tail -1 "$TMP/w.out" | python3 -c '
import json, sys
j = json.loads(sys.stdin.read())
w = j["walks"]
s = [x["speed_cm_s"] for x in w]
assert j["runs"] == 3 and len(w) == 3, j
assert abs(j["speed_cm_s"] - sum(s) / 3) < 1e-12, (j["speed_cm_s"], s)
assert len(set(s)) == 3 and j["speed_sd_cm_s"] > 0, s
assert [x["seed"] for x in w] == [1, 1 + 2**32, 1 + 2**33], [x["seed"] for x in w]
assert j["falls"] == sum(x["falls"] for x in w) and abs(j["duration_s"] - 3) < 1e-6, j
print("ok   walk --runs 3:", s)' || { echo "FAIL walk --runs report"; fails=$((fails+1)); }
# the embedded robot, probed for 1 s
"$BIN" --headless probe --seconds 1 --json >"$TMP/p.out" 2>/dev/null || { echo "FAIL probe run"; fails=$((fails+1)); }
for key in frames rate_hz jitter_p50_ms jitter_p99_ms jitter_max_ms dropped; do
  tail -1 "$TMP/p.out" | grep -q "\"$key\"" || { echo "FAIL probe report lacks $key"; fails=$((fails+1)); }
done
[ "$(stat -c %a "$TMP/config/bipedlab/key")" = 600 ] || { echo "FAIL key file not created 0600"; fails=$((fails+1)); }
# nothing listens there: a runtime failure (1), not bad input
"$BIN" --headless probe 127.0.0.1:1 --seconds 1 >/dev/null 2>&1; rc=$?
[ $rc -eq 1 ] || { echo "FAIL probe of a closed port exited $rc"; fails=$((fails+1)); }
exit $fails
