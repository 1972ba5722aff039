#!/usr/bin/env bash
# evaluate and a policy's estimator from the command line: bad suites get one line and exit
# status 2; a policy walks with the estimator it learned with, and a conflicting --estimator is
# refused unless --override-estimator
BIN="$1"
RES="$2"
. "$(dirname "$0")/expect.sh"
suite() { printf '%s' "$2" >"$TMP/$1.json"; }
suite unknown '{"conditions": [{"name": "a", "speed": 1}]}'
suite zero_scale '{"conditions": [{"name": "a", "sim": {"physics": {"friction_scale": 0}}}]}'
suite empty '{"conditions": []}'
suite no_lengths '{"conditions": [{"name": "a", "durations_s": []}]}'
suite twice '{"conditions": [{"name": "a"}, {"name": "a"}]}'
suite bad_sim_key '{"conditions": [{"name": "a", "sim": {"servo": {"colour": 1}}}]}'
expect eval_unknown_key "unknown.json: conditions[0].speed: unknown field" --headless evaluate --gait-mode --suite "$TMP/unknown.json"
expect eval_zero_scale "zero_scale.json: conditions[0].sim: the sim config refuses this overlay:" --headless evaluate --gait-mode --suite "$TMP/zero_scale.json"
expect eval_empty "empty.json: conditions: expected at least one condition" --headless evaluate --gait-mode --suite "$TMP/empty.json"
expect eval_no_lengths "no_lengths.json: conditions[0].durations_s: expected at least one walk length" --headless evaluate --gait-mode --suite "$TMP/no_lengths.json"
expect eval_twice "twice.json: conditions[1].name: 'a' is given twice" --headless evaluate --gait-mode --suite "$TMP/twice.json"
expect eval_bad_sim_key "servo.colour: unknown field" --headless evaluate --gait-mode --suite "$TMP/bad_sim_key.json"
expect eval_missing "cannot open" --headless evaluate --gait-mode --suite "$TMP/none.json"
expect eval_no_subject "evaluate: give --policy FILE or --gait-mode" --headless evaluate
expect eval_connect "evaluate: only on embedded simulated robots" --headless evaluate --gait-mode --connect 127.0.0.1:1
expect eval_robots "--robots: expected an integer in [1, 1000], got 0" --headless evaluate --gait-mode --robots 0
# a policy that learned with the rolling-contact estimator (a tiny experiment)
cat >"$TMP/tiny.json" <<JSON
{"seed": 3, "estimator": "$RES/robot/estimator-rolling.json",
 "record": {"cycles": 1, "runs": 1}, "fit": {"hidden": 12, "augment": 0, "mse": 1000, "max_epochs": 300},
 "check_s": 1, "learn": {"minutes": 0.05, "episode_s": 2, "learner": {"cap": 1, "actor_hidden": 8, "critic_hidden": 12}},
 "eval": {"short_s": 1, "long_s": 1}}
JSON
"$BIN" --headless experiment "$TMP/tiny.json" --out "$TMP/run" --quiet >/dev/null 2>"$TMP/exp.err" \
  || { echo "FAIL the tiny experiment:"; cat "$TMP/exp.err"; exit 1; }
P="$TMP/run/policy_optimized.json"
estimator_of() { python3 -c 'import json,sys; print(json.loads(sys.stdin.read().splitlines()[-1])["estimator_config"])'; }
got=$("$BIN" --headless walk --policy "$P" --duration 1 --quiet --json | estimator_of)
if [ "$got" != "$RES/robot/estimator-rolling.json" ]; then echo "FAIL walk default estimator: $got"; fails=$((fails+1)); else echo "ok   walk uses the policy's estimator: $got"; fi
expect walk_conflict "the policy learned with another estimator" --headless walk --policy "$P" --duration 1 --estimator "$RES/robot/estimator.json"
expect eval_conflict "the policy learned with another estimator" --headless evaluate --policy "$P" --estimator "$RES/robot/estimator.json" --suite "$TMP/unknown.json"
got=$("$BIN" --headless walk --policy "$P" --duration 1 --estimator "$RES/robot/estimator.json" --override-estimator --quiet --json | estimator_of)
if [ "$got" != "$RES/robot/estimator.json" ]; then echo "FAIL --override-estimator: $got"; fails=$((fails+1)); else echo "ok   --override-estimator walks with $got"; fi
"$BIN" --headless walk --policy "$P" --duration 1 --estimator "$RES/robot/estimator-rolling.json" --quiet >/dev/null 2>&1 \
  || { echo "FAIL the same estimator given explicitly was refused"; fails=$((fails+1)); }
[ $fails -eq 0 ] && echo "all passed"
exit $fails
