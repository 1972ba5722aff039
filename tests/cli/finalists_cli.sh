#!/usr/bin/env bash
# finalists: a finished run's re-tested finalists as policy files. Cross-check: the finalist the
# selection shipped walks exactly as policy_optimized.json does; the others carry their own
# actors. Bad input gets one line and exit status 2.
BIN="$1"
RES="$2"
. "$(dirname "$0")/expect.sh"
# a tiny run: three episodes of 2 s with a 1 s test after each, the two best re-tested once
tiny() {
  cat <<JSON
{"seed": 4, "record": {"cycles": 1, "runs": 1},
 "fit": {"hidden": 12, "augment": 0, "mse": 1000, "max_epochs": 300}, "check_s": 1,
 "learn": {"minutes": 0.2, "episode_s": 2, "test_every": 1, "test_s": 1, $1
           "learner": {"cap": 1, "actor_hidden": 8, "critic_hidden": 12}},
 "eval": {"short_s": 1, "long_s": 1}}
JSON
}
tiny '"retest": {"finalists": 2, "runs": 1, "s": 1},' >"$TMP/retest.json"
tiny '' >"$TMP/plain.json"
for c in retest plain; do
  "$BIN" --headless experiment "$TMP/$c.json" --out "$TMP/$c" --quiet >/dev/null 2>"$TMP/exp.err" \
    || { echo "FAIL the tiny experiment $c:"; cat "$TMP/exp.err"; exit 1; }
done
"$BIN" --headless finalists "$TMP/retest" --quiet --json | tail -1 >"$TMP/fin.json" \
  || { echo "FAIL finalists on a finished run"; exit 1; }
python3 - "$TMP" <<'PY' || fails=$((fails+1))
import json, sys
t = sys.argv[1]
fin = json.load(open(f"{t}/fin.json"))
rep = json.load(open(f"{t}/retest/report.json"))
want = [r["episode"] for r in rep["retest"] if not r.get("initial")]
got = [f["episode"] for f in fin["finalists"]]
assert got == want, f"finalists {got}, the report re-tested {want}"
actors = [json.load(open(f["policy"]))["actor"]["actor"] for f in fin["finalists"]]
assert actors[0] != actors[1], "two finalists with the same actor"
shipped = json.load(open(f"{t}/retest/policy_optimized.json"))
sel = rep["selected_test_episode"]
assert sel in got, f"the selected test {sel} is not among the finalists {got}"
f = next(f for f in fin["finalists"] if f["episode"] == sel)
assert json.load(open(f["policy"]))["actor"]["actor"] == shipped["actor"]["actor"]
open(f"{t}/selected", "w").write(f["policy"])
print(f"ok   finalists {got} as the report's re-tests; the selected one is ep {sel}")
PY
walk() { "$BIN" --headless walk --policy "$1" --duration 2 --seed 9 --quiet --json | tail -1 |
  python3 -c 'import json,sys; r=json.loads(sys.stdin.read()); print(r["speed_cm_s"], r["distance_m"], r["falls"])'; }
a=$(walk "$TMP/retest/policy_optimized.json"); b=$(walk "$(cat "$TMP/selected")")
if [ -z "$a" ] || [ "$a" != "$b" ]; then echo "FAIL the selected finalist walks '$b', the shipped policy '$a'"; fails=$((fails+1)); else echo "ok   the selected finalist walks as the shipped policy: $a"; fi
expect no_retest "no re-tested finalists (learn.retest.finalists 0)" --headless finalists "$TMP/plain"
expect no_run "no experiment.db (not a run's --out)" --headless finalists "$TMP"
expect no_dir "finalists: expected one run directory" --headless finalists
[ $fails -eq 0 ] && echo "all passed"
exit $fails
