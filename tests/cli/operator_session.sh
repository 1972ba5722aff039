#!/usr/bin/env bash
# the quick experiment on a hardware-like simulated robot (bipedlab-resident --as-hardware, in
# lockstep) with a scripted operator who stands the robot up after each prompt (SIGUSR1, the
# resident's local operator channel): it completes; every reset is a fall or an episode start
# and each was the operator's; the episodes start upright; a fall ends its episode with the
# penalty. A controller cannot do the operator's work (simulator controls are refused), and
# without an operator on a terminal or --operator-command the command refuses to start.
set -u
BIN="$1"; RESIDENT="$2"; RES="$3"
TMP="$(mktemp -d)"; PID=""
trap 'kill $PID 2>/dev/null; wait $PID 2>/dev/null; rm -rf "$TMP"' EXIT
export XDG_CONFIG_HOME="$TMP/config"
. "$(dirname "$0")/expect.sh"
"$RESIDENT" --backend sim --as-hardware --lockstep --port 0 --port-file "$TMP/port" \
  --calibration "$TMP/cal.json" --report "$TMP/resident.json" --quiet 2>"$TMP/res.err" &
PID=$!
for _ in $(seq 100); do [ -s "$TMP/port" ] && break; sleep 0.05; done
[ -s "$TMP/port" ] || { echo "FAIL the resident did not start: $(cat "$TMP/res.err")"; exit 1; }
ADDR="127.0.0.1:$(cat "$TMP/port")"
expect no_operator "has no simulator resets: an operator stands it up before each episode" \
  --headless walk --gait-mode --duration 1 --connect "$ADDR" </dev/null
expect hold_on_hardware "--hold: only on a simulated robot in lockstep (with simulator controls)" \
  --headless walk --gait-mode --duration 1 --connect "$ADDR" --hold torso --operator-command true
# the operator: one line per prompt, then the hands (a short wait: the resident polls its signal)
OP="echo \"\$BIPEDLAB_PROMPT_KIND\" >>'$TMP/prompts'; kill -USR1 $PID; sleep 0.1"
"$BIN" --headless experiment "$RES/experiments/quick.json" --out "$TMP/run" --connect "$ADDR" \
  --operator-command "$OP" --quiet --json >"$TMP/exp.json" 2>"$TMP/exp.err" ||
  { echo "FAIL experiment: $(tail -3 "$TMP/exp.err")"; exit 1; }
cp "$TMP/prompts" "$TMP/prompts1"
# the operator stops the run at a prompt; --resume goes on from its last checkpoint, with an
# operator again, to the end
STOPPER="n=\$(cat '$TMP/stops' 2>/dev/null | wc -l); echo x >>'$TMP/stops'; [ \$n -lt 12 ] || exit 3; kill -USR1 $PID; sleep 0.1"
"$BIN" --headless experiment "$RES/experiments/quick.json" --out "$TMP/stopped" --connect "$ADDR" \
  --operator-command "$STOPPER" --quiet --json >"$TMP/stop.json" 2>"$TMP/stop.err"; rc=$?
if [ $rc -ne 1 ] || ! grep -q "the operator command stopped the job (exit status 3)" "$TMP/stop.err"; then
  echo "FAIL the operator's stop: rc=$rc"; tail -3 "$TMP/stop.err"; fails=$((fails+1))
else
  echo "ok   the operator's stop: $(grep -m1 'stopped the job' "$TMP/stop.err")"
fi
"$BIN" --headless experiment --resume "$TMP/stopped" --connect "$ADDR" --operator-command "$OP" \
  --quiet --json >"$TMP/resume.json" 2>"$TMP/resume.err" &&
  grep -q '"improvement_pct"' "$TMP/resume.json" && echo "ok   --resume after the operator's stop" ||
  { echo "FAIL --resume after the operator's stop: $(tail -3 "$TMP/resume.err")"; fails=$((fails+1)); }
kill -TERM $PID; wait $PID; PID=""
python3 - "$TMP/exp.json" "$TMP/prompts1" "$TMP/resident.json" "$TMP/run/episodes.csv" "$TMP/prompts" <<'PY' || fails=$((fails+1))
import csv, json, sys
r = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
prompts = open(sys.argv[2]).read().split()
res = json.load(open(sys.argv[3]))
op = r["operator"]
assert op["resets"] == op["falls_seen"] + op["episode_starts"], op
assert op["fall_resets"] == op["falls_seen"] and op["retries"] == 0, op
assert op["resets"] == len(prompts), (op, len(prompts))
# every action of the resident was an operator's: the three runs' (the stopped one's 12)
assert res["operator_actions"] == len(open(sys.argv[5]).read().split()) + 12, res
assert prompts.count("fall") == op["falls_seen"], prompts
assert op["falls_seen"] == r["falls_learning"] + r["falls_eval"] + sum(t["fell"] for t in r["tests"]), (op, r)
assert op["max_start_tilt_deg"] <= 10.0, op
assert res["backend"] == "sim-as-hardware", res
eps = list(csv.DictReader(open(sys.argv[4])))
full = max(int(e["steps"]) for e in eps)
kept = [float(e["reward_sum"]) / int(e["steps"]) for e in eps if e["fell"] == "0"]
for e in eps:
    if e["fell"] == "1":  # ended early, with the penalty (1000) in its sum
        assert int(e["steps"]) < full, e
        assert float(e["reward_sum"]) < max(kept) * int(e["steps"]) - 900, e
print("ok   the quick experiment with an operator: %d resets = %d falls + %d episode starts, "
      "%.1f s waiting, starts within %.1f deg of upright" % (op["resets"], op["falls_seen"],
      op["episode_starts"], op["wait_s"], op["max_start_tilt_deg"]))
PY
[ $fails -eq 0 ] || exit 1
