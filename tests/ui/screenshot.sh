#!/usr/bin/env bash
# bipedlab --screenshot writes a PNG of the window (run under xvfb-run); its options' bad input
# gets one line and exit status 2; without a display the window says so
set -u
BIN="$1"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
export XDG_CONFIG_HOME="$TMP/config"
mkdir -m 700 "$TMP/run"; export XDG_RUNTIME_DIR="$TMP/run"  # else Qt warns on stderr
fails=0
"$BIN" --screenshot "$TMP/shot.png" --after 2 --stats >"$TMP/out" 2>"$TMP/err"; rc=$?
if [ $rc -ne 0 ]; then echo "FAIL screenshot exited $rc:"; cat "$TMP/err"; fails=$((fails+1)); fi
if [ "$(head -c 8 "$TMP/shot.png" 2>/dev/null | od -An -tx1 | tr -d ' \n')" != 89504e470d0a1a0a ]; then
  echo "FAIL not a PNG"; fails=$((fails+1))
fi
size=$(stat -c %s "$TMP/shot.png" 2>/dev/null || echo 0)
[ "$size" -gt 30000 ] || { echo "FAIL the PNG is only $size bytes"; fails=$((fails+1)); }
grep -q '"view_fps"' "$TMP/out" || { echo "FAIL --stats printed no figures"; fails=$((fails+1)); }
echo "ok   screenshot: $size bytes; $(cat "$TMP/out")"
expect() {
  local name="$1" want="$2" code="$3"; shift 3
  "$BIN" "$@" >/dev/null 2>"$TMP/err"; local rc=$?
  if [ $rc -ne "$code" ] || [ "$(wc -l <"$TMP/err")" -ne 1 ] || ! grep -qF -- "$want" "$TMP/err"; then
    echo "FAIL $name: rc=$rc, wanted $code and '$want':"; cat "$TMP/err"; fails=$((fails+1))
  else
    echo "ok   $name: $(cat "$TMP/err")"
  fi
}
expect bad_after "--after: expected a number in [0.1, 600], got -1" 2 --screenshot "$TMP/x.png" --after -1
expect after_alone "--after: only with --screenshot" 2 --after 2
expect bad_connect "--connect: expected HOST:PORT, got 'nohost'" 2 --connect nohost
expect gui_only "--screenshot: only for the desktop window" 2 --headless probe --screenshot x.png
expect stray_word "unexpected argument 'dance'" 2 dance
echo "not a log" > "$TMP/notes.txt"
expect replay_not_a_log "--replay: $TMP/notes.txt: not a BipedLab session log" 2 --screenshot "$TMP/r.png" --replay "$TMP/notes.txt"
expect replay_headless "--replay: only for the desktop window" 2 --headless probe --replay "$TMP/notes.txt"
expect replay_connect "--replay: not with --experiment or --connect" 2 --replay "$TMP/notes.txt" --connect 127.0.0.1:1
DISPLAY= expect no_display "no display" 1
exit $fails
