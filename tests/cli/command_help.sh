#!/bin/bash
# each headless command's own --help (its synopsis, options and an example, the common options),
# and an unknown command refused with exit 2 whatever follows it (issue: per-command help)
BIN="$1"
. "$(dirname "$0")/expect.sh"
commands="probe fit-ip walk evaluate finalists experiment config-keys record export replay-estimator log-info identify-routine identify sweep falls getup"
for c in $commands; do
  "$BIN" --headless "$c" --help >"$TMP/out" 2>"$TMP/err"; rc=$?
  if [ $rc -ne 0 ] || ! head -1 "$TMP/out" | grep -qF "usage: bipedlab --headless $c" ||
     ! grep -q "^Example:" "$TMP/out" || ! grep -qF -- "--report FILE" "$TMP/out"; then
    echo "FAIL $c --help: rc=$rc"; head -3 "$TMP/out"; cat "$TMP/err"; fails=$((fails+1)); continue
  fi
  # its own text only: no other command's synopsis line
  for o in $commands; do
    [ "$o" = "$c" ] && continue
    if grep -qE "^  $o( |$)" "$TMP/out"; then
      echo "FAIL $c --help shows $o's synopsis"; fails=$((fails+1))
    fi
  done
  # the example runs this command
  grep -A1 "^Example:" "$TMP/out" | tail -1 | grep -qF -- "--headless $c" ||
    { echo "FAIL $c --help: the example is not of $c"; fails=$((fails+1)); }
  echo "ok   $c --help ($(wc -l <"$TMP/out") lines)"
done
# walk's help names its own options with their defaults
"$BIN" --headless walk --help >"$TMP/out"
for want in "--duration S" "(default 60)" "--runs N" "--override-estimator"; do
  grep -qF -- "$want" "$TMP/out" || { echo "FAIL walk --help lacks '$want'"; fails=$((fails+1)); }
done
# the program's help lists every command
"$BIN" --help >"$TMP/out"; rc=$?
[ $rc -eq 0 ] || { echo "FAIL --help: rc=$rc"; fails=$((fails+1)); }
for c in $commands; do
  grep -qE "^  $c( |$)" "$TMP/out" || { echo "FAIL --help lacks $c"; fails=$((fails+1)); }
done
expect unknown_with_help "unknown command 'no-such-command' (expected one of: probe," \
  --headless no-such-command --help
expect unknown_plain "unknown command 'no-such-command'" --headless no-such-command
expect unknown_with_args "unknown command 'walkk'" --headless walkk --policy x --help
[ $fails -eq 0 ] || { echo "$fails failures"; exit 1; }
echo "all passed"
