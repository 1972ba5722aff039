#!/usr/bin/env bash
# identify and identify-routine from the command line (docs/identify.md): bad input gets one line
# and exit status 2 (an unknown parameter, a log without the routine, a routine whose excitation
# is missing, a bad sim config); a recorded routine's lag-only fit writes a sim.json the resident
# takes as its --sim-config and an overlay an evaluation suite takes as a condition
BIN="$1"
RESIDENT="$2"
. "$(dirname "$0")/expect.sh"
printf '{"servo": {"strength_scale": 9}}' >"$TMP/bad-sim.json"
printf '{"servo": {"speed_lag_s": 0.05}}' >"$TMP/lag.json"
"$BIN" --headless record --out "$TMP/walk.blog" --duration 1 --quiet >/dev/null 2>&1 ||
  { echo "FAIL record"; exit 1; }
"$BIN" --headless identify-routine --out "$TMP/r.blog" --sim-config "$TMP/lag.json" --seed 4 \
  --quiet --json >"$TMP/rec.json" 2>"$TMP/rec.err" || { echo "FAIL identify-routine"; cat "$TMP/rec.err"; exit 1; }
grep -q '"ok":true' "$TMP/rec.json" || { echo "FAIL identify-routine report"; fails=$((fails+1)); }
expect id_no_log "identify: expected a session log: identify LOG" --headless identify
expect id_unknown_param "--params: unknown parameter 'stiffness' (expected some of: strength_scale," \
  --headless identify "$TMP/r.blog" --params strength_scale,stiffness
expect id_no_routine "walk.blog: no identification routine in this log (record one with identify-routine)" \
  --headless identify "$TMP/walk.blog"
expect id_missing "cannot open $TMP/none.blog" --headless identify "$TMP/none.blog"
expect id_bad_sim "servo.strength_scale: expected a number in [0.1, 5], got 9" \
  --headless identify "$TMP/r.blog" --sim-config "$TMP/bad-sim.json"
expect id_bad_out "--out: cannot create $TMP/no/dir/fit.json" \
  --headless identify "$TMP/r.blog" --out "$TMP/no/dir/fit.json"
expect routine_bad_sim "servo.strength_scale: expected a number in [0.1, 5], got 9" \
  --headless identify-routine --out "$TMP/x.blog" --sim-config "$TMP/bad-sim.json"
expect routine_no_out "identify-routine: --out FILE.blog is required" --headless identify-routine
# a routine log cut before its gait segment: the segment is missing
head -c 1000000 "$TMP/r.blog" >"$TMP/cut.blog"
expect id_cut "of the routine is missing (the log stops before it or was cut)" --headless identify "$TMP/cut.blog"
# the lag alone (no simulation search: the recorded speeds against the simulated ones shifted)
"$BIN" --headless identify "$TMP/r.blog" --params speed_lag_s --out "$TMP/fit.json" \
  --overlay "$TMP/overlay.json" --quiet --json \
  >"$TMP/id.json" 2>"$TMP/id.err" || { echo "FAIL identify: $(cat "$TMP/id.err")"; fails=$((fails+1)); }
python3 - "$TMP/id.json" "$TMP/fit.json" <<'PY' || fails=$((fails+1))
import json, sys
r = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
p = r["params"][0]
assert p["name"] == "speed_lag_s" and abs(p["fitted"] - 0.05) < 1e-9 and p["determined"], p
assert r["residuals_rms_after"]["speed_deg/s"] < 0.5 * r["residuals_rms_before"]["speed_deg/s"], r
f = json.load(open(sys.argv[2]))
assert f["format"] == "bipedlab-sim" and abs(f["servo"]["speed_lag_s"] - 0.05) < 1e-9, f
print("ok   identify speed_lag_s: 0.10 ->", p["fitted"], "s; speed rms",
      round(r["residuals_rms_before"]["speed_deg/s"], 2), "->", round(r["residuals_rms_after"]["speed_deg/s"], 2))
PY
"$RESIDENT" --backend sim --mode stand --duration 0.2 --lockstep --sim-config "$TMP/fit.json" --quiet \
  >/dev/null 2>"$TMP/res.err" || { echo "FAIL the resident refuses the fitted sim.json: $(cat "$TMP/res.err")"; fails=$((fails+1)); }
python3 - "$TMP/overlay.json" "$TMP/suite.json" <<'PY' || fails=$((fails+1))
import json, sys
o = json.load(open(sys.argv[1]))
assert o == {"servo": {"speed_lag_s": 0.05, "voltage": 12.0}}, o
json.dump({"description": "the identified robot as a condition", "robots": 1, "seed": 1,
           "conditions": [{"name": "identified", "sim": o, "durations_s": [3]}]},
          open(sys.argv[2], "w"))
PY
"$BIN" --headless evaluate --gait-mode --suite "$TMP/suite.json" --no-baseline --quiet --json \
  >"$TMP/eval.json" 2>"$TMP/eval.err" || { echo "FAIL evaluate: $(cat "$TMP/eval.err")"; fails=$((fails+1)); }
grep -q '"name":"identified"' "$TMP/eval.json" && echo "ok   the overlay as an evaluation condition" ||
  { echo "FAIL the evaluation lacks the identified condition"; fails=$((fails+1)); }
# walk and experiment take the fitted robot as their embedded robot's --sim-config (only there)
expect walk_sim_connect "--sim-config: only for the embedded robot" \
  --headless walk --gait-mode --connect 127.0.0.1:9 --sim-config "$TMP/fit.json"
expect walk_bad_sim "servo.strength_scale: expected a number in [0.1, 5], got 9" \
  --headless walk --gait-mode --sim-config "$TMP/bad-sim.json"
printf '{"physics": {"friction_scale": 0.25}}' >"$TMP/ice.json"
for sim in none ice; do
  extra=(); [ "$sim" = ice ] && extra=(--sim-config "$TMP/ice.json")
  "$BIN" --headless walk --gait-mode --duration 4 --quiet --json "${extra[@]}" >"$TMP/walk-$sim.json" \
    2>"$TMP/walk.err" || { echo "FAIL walk ($sim): $(cat "$TMP/walk.err")"; fails=$((fails+1)); }
done
python3 - "$TMP/walk-none.json" "$TMP/walk-ice.json" <<'PY' || fails=$((fails+1))
import json, sys
a, b = (json.loads(open(f).read().strip().splitlines()[-1]) for f in sys.argv[1:3])
assert a["speed_cm_s"] != b["speed_cm_s"], (a["speed_cm_s"], b["speed_cm_s"])
print("ok   walk --sim-config: friction x0.25 walks %.2f cm/s, nominal %.2f" % (b["speed_cm_s"], a["speed_cm_s"]))
PY
[ "$fails" -eq 0 ] && echo "all ok" || { echo "$fails failures"; exit 1; }
