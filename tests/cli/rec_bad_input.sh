#!/usr/bin/env bash
# session logs from the command line: bad input gets one line and exit status 2; a log cut
# short (a crash, here a SIGKILL) is used up to its last whole record with one warning line
BIN="$1"
. "$(dirname "$0")/expect.sh"
printf 'not a log at all\n' >"$TMP/text.blog"
printf 'BLOG\r\n\032\n\001\000' >"$TMP/short.blog"
printf '{"oops": 1}' >"$TMP/bad-estimator.json"
expect rec_no_out "record: --out FILE is required" --headless record
expect rec_bad_duration "--duration: expected a number in [0.01, 604800], got -1" --headless record --out "$TMP/x.blog" --duration -1
expect rec_bad_mode "--mode: unknown value 'dance'" --headless record --out "$TMP/x.blog" --mode dance
expect rec_bad_connect "--connect: expected HOST:PORT, got 'nowhere'" --headless record --out "$TMP/x.blog" --connect nowhere
expect rec_realtime_remote "--realtime: only for the embedded robot" --headless record --out "$TMP/x.blog" --connect 127.0.0.1:1 --realtime
expect rec_observe_lockstep "--mode none: the embedded lockstep robot only moves when stepped" --headless record --out "$TMP/x.blog" --mode none
expect rec_bad_out "--out: cannot create $TMP/no/dir/x.blog" --headless record --out "$TMP/no/dir/x.blog" --duration 0.1
expect exp_no_log "export: expected a session log: export LOG" --headless export --csv "$TMP/x.csv"
expect exp_no_format "export: give --csv FILE.csv and/or --mcap FILE.mcap" --headless export "$TMP/text.blog"
expect exp_missing "cannot open $TMP/missing.blog: No such file or directory" --headless export "$TMP/missing.blog" --csv "$TMP/x.csv"
expect exp_not_log "text.blog: not a BipedLab session log" --headless export "$TMP/text.blog" --mcap "$TMP/x.mcap"
expect exp_short_header "short.blog: the session log header is truncated" --headless export "$TMP/short.blog" --csv "$TMP/x.csv"
expect exp_dir "is a directory, not a session log" --headless export "$TMP" --csv "$TMP/x.csv"
expect exp_extra_arg "export: unexpected argument 'more'" --headless export "$TMP/text.blog" more --csv "$TMP/x.csv"
expect replay_no_log "replay-estimator: expected a session log" --headless replay-estimator
expect replay_not_log "not a BipedLab session log" --headless replay-estimator "$TMP/text.blog"
expect info_missing "cannot open $TMP/nope.blog" --headless log-info "$TMP/nope.blog"
# a real recording, its exports and its replay
"$BIN" --headless record --out "$TMP/s.blog" --duration 1 --quiet --json >"$TMP/rec.json" 2>"$TMP/rec.err" \
  || { echo "FAIL record run"; cat "$TMP/rec.err"; fails=$((fails+1)); }
tail -1 "$TMP/rec.json" | grep -q '"frames":101' || { echo "FAIL record: not 101 frames: $(tail -1 "$TMP/rec.json")"; fails=$((fails+1)); }
expect exp_bad_out "--csv: cannot create $TMP/no/dir/x.csv" --headless export "$TMP/s.blog" --csv "$TMP/no/dir/x.csv"
expect exp_bad_encoding "--mcap-encoding: unknown value 'xml' (expected one of: protobuf, json)" --headless export "$TMP/s.blog" --mcap "$TMP/x.mcap" --mcap-encoding xml
expect exp_bad_compression "--mcap-compression: unknown value 'lz4' (expected one of: zstd, none)" --headless export "$TMP/s.blog" --mcap "$TMP/x.mcap" --mcap-compression lz4
expect exp_encoding_no_mcap "--mcap-encoding: only with --mcap" --headless export "$TMP/s.blog" --csv "$TMP/x.csv" --mcap-encoding json
expect replay_bad_estimator "bad-estimator.json" --headless replay-estimator "$TMP/s.blog" --estimator "$TMP/bad-estimator.json"
"$BIN" --headless replay-estimator "$TMP/s.blog" --quiet --json >"$TMP/replay.json" 2>&1 \
  && tail -1 "$TMP/replay.json" | grep -q '"identical":true' \
  || { echo "FAIL replay not identical: $(tail -1 "$TMP/replay.json")"; fails=$((fails+1)); }
# the log cut inside its last records: exit 0, the valid part exported, one warning line
size=$(stat -c %s "$TMP/s.blog")
head -c $((size - 700)) "$TMP/s.blog" >"$TMP/cut.blog"
"$BIN" --headless export "$TMP/cut.blog" --csv "$TMP/cut.csv" --quiet --json >"$TMP/cut.json" 2>"$TMP/cut.err"; rc=$?
if [ $rc -ne 0 ] || [ "$(wc -l <"$TMP/cut.err")" -ne 1 ] || ! grep -q "warning: .*cut.blog stops at byte .* (record .*): truncated record" "$TMP/cut.err"; then
  echo "FAIL truncated export: rc=$rc"; cat "$TMP/cut.err"; fails=$((fails+1))
else
  echo "ok   truncated_export: $(cat "$TMP/cut.err")"
fi
rows=$(($(wc -l <"$TMP/cut.csv") - 1))
[ "$rows" -eq 100 ] || { echo "FAIL truncated export: $rows rows, expected 100"; fails=$((fails+1)); }
tail -1 "$TMP/cut.json" | grep -q '"log_complete":false' || { echo "FAIL truncated export report"; fails=$((fails+1)); }
# a real-time recording killed with SIGKILL reads back
"$BIN" --headless record --realtime --out "$TMP/k.blog" --duration 60 --quiet >/dev/null 2>&1 &
pid=$!
for _ in $(seq 100); do [ -s "$TMP/k.blog" ] && break; sleep 0.05; done
sleep 1.5
kill -9 $pid; wait $pid 2>/dev/null
"$BIN" --headless log-info "$TMP/k.blog" --quiet --json >"$TMP/k.json" 2>"$TMP/k.err"; rc=$?
frames=$(tail -1 "$TMP/k.json" | sed -n 's/.*"state":\([0-9]*\).*/\1/p')
if [ $rc -ne 0 ] || [ -z "$frames" ] || [ "$frames" -lt 50 ]; then
  echo "FAIL killed recording: rc=$rc, frames '$frames'"; cat "$TMP/k.err"; fails=$((fails+1))
else
  echo "ok   killed_recording: $frames frames read back $(cat "$TMP/k.err")"
fi
exit $fails
