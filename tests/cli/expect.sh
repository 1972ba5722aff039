# expect.sh: sourced by the CLI tests, after BIN is set. It gives the script a fresh $TMP
# (removed at exit) and a fresh user (XDG_CONFIG_HOME under it: the key file is created on first
# start). `expect NAME WANTED ARGS...` runs $BIN with ARGS and
# checks it exits 2 with exactly one stderr line containing WANTED; counts failures in $fails.
set -u
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
export XDG_CONFIG_HOME="$TMP/config"
fails=0
expect() {
  local name="$1" want="$2"; shift 2
  "$BIN" "$@" >"$TMP/out" 2>"$TMP/err"; local rc=$?
  local lines; lines=$(wc -l <"$TMP/err")
  if [ $rc -ne 2 ] || [ "$lines" -ne 1 ] || ! grep -qF -- "$want" "$TMP/err"; then
    echo "FAIL $name: rc=$rc, $lines stderr lines, wanted '$want':"; cat "$TMP/err"; fails=$((fails+1))
  else
    echo "ok   $name: $(cat "$TMP/err")"
  fi
}
