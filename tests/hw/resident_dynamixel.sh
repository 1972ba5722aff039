#!/usr/bin/env bash
# resident_dynamixel.sh RESIDENT EMULATOR: bipedlab-resident --backend dynamixel on two emulated
# buses (bipedlab-bus-emulator --bioloid), the IMU and touch sensors from fake device files:
# --scan finds exactly the emulated IDs, serving runs ~100 Hz cycles without errors, bad input
# exits 2 with one line, and a pty closed mid-run gives the fault state, not a crash.
set -u
BIN="$1"; EMU="$2"
TMP="$(mktemp -d)"
PY=/usr/bin/python3
EPID=""
cleanup() { exec 3>&- 2>/dev/null; [ -n "$EPID" ] && kill "$EPID" 2>/dev/null; wait 2>/dev/null; rm -rf "$TMP"; }
trap cleanup EXIT
source "$(dirname "$0")/../cli/expect.sh"
check() {  # check NAME PYTHON-EXPRESSION-ON-r (r = the JSON report on the last stdout line)
  if tail -1 "$TMP/out" | $PY -c "import json,sys; r=json.load(sys.stdin); sys.exit(0 if ($2) else 1)"; then
    echo "ok   $1"
  else
    echo "FAIL $1: $(tail -1 "$TMP/out")"; cat "$TMP/err"; fails=$((fails+1))
  fi
}

mkfifo "$TMP/cmd"
"$EMU" --bioloid --pty-file "$TMP/ptys" --duration 80 <"$TMP/cmd" >"$TMP/emu.out" 2>&1 &
EPID=$!
exec 3>"$TMP/cmd"
for _ in $(seq 100); do [ -s "$TMP/ptys" ] && break; sleep 0.05; done
PTY1=$(awk '$2 == 1 {print $3}' "$TMP/ptys"); PTY2=$(awk '$2 == 2 {print $3}' "$TMP/ptys")
[ -n "$PTY1" ] && [ -n "$PTY2" ] || { echo "FAIL emulator did not start"; cat "$TMP/emu.out"; exit 1; }

mkdir "$TMP/iio"
for f in in_anglvel_x_raw in_anglvel_y_raw in_anglvel_z_raw in_accel_x_raw in_accel_y_raw; do echo 0 >"$TMP/iio/$f"; done
echo 306 >"$TMP/iio/in_accel_z_raw"; echo 0.000872664 >"$TMP/iio/in_anglvel_scale"; echo 0.032685 >"$TMP/iio/in_accel_scale"
echo 1 >"$TMP/touch_l"; echo 1 >"$TMP/touch_r"
hwconfig() {  # hwconfig FILE DEV1 DEV2 MARGIN_MS
  cat >"$1" <<JSON
{"format": "bipedlab-hardware", "version": 1,
 "buses": [{"bus": 1, "device": "$2", "latency_margin_ms": $4},
           {"bus": 2, "device": "$3", "latency_margin_ms": $4}],
 "servo": {"torque_fade_s": 0.5, "fault_hold_s": 0.3},
 "imu": {"type": "iio", "device_dir": "$TMP/iio"},
 "touch": {"left": {"type": "file", "path": "$TMP/touch_l"}, "right": {"type": "file", "path": "$TMP/touch_r"}}}
JSON
}
hwconfig "$TMP/scan.json" "$PTY1" "$PTY2" 10.0
hwconfig "$TMP/hw.json" "$PTY1" "$PTY2" 100.0
KEY="$TMP/key"; printf '%064x\n' 9 >"$KEY"; chmod 600 "$KEY"

# --scan: exactly IDs 1..18, 9 per bus, none on the wrong bus
"$BIN" --backend dynamixel --scan --hw-config "$TMP/scan.json" --json >"$TMP/out" 2>"$TMP/err"
echo "scan exit $?"
check "scan finds the 18 emulated IDs" "sorted(s['id'] for s in r['servos']) == list(range(1, 19)) and r['wrong_bus'] == 0 and r['ok']"
check "scan: model 12, firmware 24, 12 V" "all(s['model'] == 12 and s['firmware'] == 24 and s['voltage_v'] == 12.0 for s in r['servos'])"
"$BIN" --backend dynamixel --scan --bus "$PTY2" --hw-config "$TMP/scan.json" --json >"$TMP/out" 2>"$TMP/err"
check "scan --bus: only bus 2's nine" "sorted(s['id'] for s in r['servos']) == list(range(2, 19, 2))"

# bad input: one line, exit 2
expect "dynamixel refuses --lockstep" "--lockstep: not available with --backend dynamixel" --backend dynamixel --lockstep --hw-config "$TMP/hw.json"
expect "dynamixel refuses --mode" "--mode: not available with --backend dynamixel" --backend dynamixel --mode gait
expect "dynamixel refuses --calibrate" "--calibrate: not available" --backend dynamixel --calibrate "$TMP/c.json"
expect "--scan needs dynamixel" "--scan: needs --backend dynamixel" --scan
expect "unknown backend" "(expected one of: sim, dynamixel)" --backend servo
expect "missing hw config" "nope.json: cannot open file" --backend dynamixel --hw-config "$TMP/nope.json" --key "$KEY"
hwconfig "$TMP/bad.json" "$PTY1" "/dev/ttyBIPEDLAB9" 15.0
expect "missing serial device" "bus 2: /dev/ttyBIPEDLAB9: no such serial device" --backend dynamixel --hw-config "$TMP/bad.json" --key "$KEY"
sed 's/"servo": {/"servo": {"colour": 1, /' "$TMP/hw.json" >"$TMP/bad2.json"
expect "unknown config key" "servo.colour: unknown field" --backend dynamixel --hw-config "$TMP/bad2.json" --key "$KEY"

# serving for 3 s: ~300 cycles, no transport or device errors
"$BIN" --backend dynamixel --hw-config "$TMP/hw.json" --port 0 --key "$KEY" --duration 3 --json \
  >"$TMP/out" 2>"$TMP/err"
echo "serve exit $?"
check "serving: ~100 Hz, no errors" "r['ok'] and r['control_cycles'] >= 290 and all(b['timeouts'] <= 2 and b['checksum_errors'] == 0 and b['device_errors'] == 0 and b['cycles'] >= 290 for b in r['hardware']['buses'])"
# the bus health on the terminal at the end: a line per bus and the backend's
if grep -q "^resident: bus 1 ($PTY1): .* cycles, .* ms mean / .* ms max (.* on the wire); .* timeouts, 0 checksum errors, 0 device errors" "$TMP/err" &&
   grep -q "^resident: bus 2 ($PTY2): " "$TMP/err" && grep -q "^resident: servos: no fault; " "$TMP/err"; then
  echo "ok   serving: the bus health summary on stderr"
else
  echo "FAIL serving: no bus health summary on stderr"; cat "$TMP/err"; fails=$((fails+1))
fi

# a pty closed mid-run: fault flagged, served on, a clean exit 1 with the reason
"$BIN" --backend dynamixel --hw-config "$TMP/hw.json" --port 0 --key "$KEY" --duration 3 --quiet --json \
  >"$TMP/out" 2>"$TMP/err" &
RPID=$!
sleep 1.5
echo "close 2" >&3
wait $RPID; rc=$?
if [ $rc -eq 1 ]; then echo "ok   closed pty: exit 1"; else echo "FAIL closed pty: exit $rc"; cat "$TMP/err"; fails=$((fails+1)); fi
check "closed pty: the fault names bus 2, the loop kept cycling" "not r['ok'] and 'bus 2' in r['error'] and r['hardware']['faulted'] and r['control_cycles'] >= 250"

echo "quit" >&3
[ $fails -eq 0 ] || { echo "$fails failures"; exit 1; }
echo "all ok"
