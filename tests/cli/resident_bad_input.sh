#!/usr/bin/env bash
# every bad input of bipedlab-resident: exit status 2 and one line naming what is wrong
BIN="$1"; RES="$2"
. "$(dirname "$0")/expect.sh"
# the fresh user's key, made before the first start (which would otherwise say it created one)
mkdir -p "$XDG_CONFIG_HOME/bipedlab"
printf '%064x\n' 7 >"$XDG_CONFIG_HOME/bipedlab/key"; chmod 600 "$XDG_CONFIG_HOME/bipedlab/key"
sed 's/"L3": 74.9, //' "$RES/robot/bioloid.json" >"$TMP/no_l3.json"
sed 's/"id": 17,/"id": "x",/' "$RES/robot/bioloid.json" >"$TMP/bad_id.json"
printf '<mujoco><worldbody><body name="torso"/></worldbody></mujoco>' >"$TMP/empty.xml"
printf '<mujoco><worldbody><geom type="box"/>' >"$TMP/broken.xml"
expect missing_link "no_l3.json: links_mm.L3: missing field" --describe --robot "$TMP/no_l3.json"
expect bad_id "bad_id.json: joints[17].id: expected an integer, got string" --describe --robot "$TMP/bad_id.json"
expect no_file "/nonexistent.json: cannot open file" --describe --robot /nonexistent.json
expect bad_model "empty.xml: joint 'l_shoulder_pitch' is missing" --describe --model "$TMP/empty.xml"
expect unknown_option "unknown option --speed" --describe --speed 3
expect missing_value "--robot: missing value" --describe --robot
expect urdf_no_describe "--urdf: only with --describe" --urdf "$TMP/r.urdf"
expect fox_port_file "--foxglove-port-file: only with --foxglove" --port 0 --foxglove-port-file "$TMP/fp" --duration 1
expect fox_bad_port "--foxglove: expected an integer in [0, 65535]" --port 0 --foxglove 70000 --duration 1
expect fox_bad_listen "--foxglove: bad address 'nowhere'" --port 0 --foxglove 0 --foxglove-listen nowhere --duration 1
expect fox_local "--foxglove: only when serving" --mode gait --lockstep --foxglove 0
expect tls_bad "--tls: unknown value 'yes' (expected one of: auto, on, off)" --port 0 --tls yes --duration 1
expect tls_insecure "--insecure: not with --tls on" --port 0 --tls on --insecure --duration 1
expect plain_off_loopback "--listen: refusing to serve 0.0.0.0 without TLS" --listen 0.0.0.0 --port 0 --tls off --duration 1 --quiet
expect tls_local "--tls: only when serving" --mode gait --lockstep --tls on
expect as_hw_local "--as-hardware: only when serving" --mode gait --lockstep --as-hardware
expect as_hw_dxl "--as-hardware: not available with --backend dynamixel" --backend dynamixel --as-hardware
expect rt_bad "--rt-priority: expected an integer in [0, 98]" --port 0 --rt-priority 99 --duration 1
expect rt_cpu_bad "--rt-cpu: expected an integer in [-1, 1023]" --port 0 --rt-cpu -2 --duration 1
expect urdf_bad_out "--urdf: cannot create '/nonexistent/dir/r.urdf'" --describe --urdf /nonexistent/dir/r.urdf
sed 's/"r_knee": 60/"r_knee": 140/' "$RES/gaits/initial.json" >"$TMP/gait_limit.json"
sed 's/"timestep_s": 0.0025/"timestep_s": 0.003/' "$RES/robot/sim.json" >"$TMP/sim_dt.json"
expect unknown_mode "--mode: unknown value 'dance' (expected one of: gait, stand, relax)" --mode dance --lockstep
expect negative_duration "--duration: expected a number in [0, 1e+06], got -5" --duration -5 --lockstep
expect bad_duration "--duration: expected a number, got 'long'" --duration long --lockstep
expect unknown_backend "--backend: unknown value 'ros' (expected one of: sim, dynamixel)" --backend ros
expect gait_limit "gait_limit.json: postures_deg.p1.r_knee: 140° is outside the joint's limits [-5, 130]" --gait "$TMP/gait_limit.json" --lockstep
expect no_gait "/nonexistent/gait.json: cannot open file" --gait /nonexistent/gait.json --lockstep
expect sim_config "sim_dt.json: physics.timestep_s: must divide the 10 ms control period" --sim-config "$TMP/sim_dt.json" --lockstep
expect bad_model_xml "broken.xml: MuJoCo cannot load the model" --model "$TMP/broken.xml" --lockstep
expect report_dir "--report: cannot write '/nonexistent/dir/r.json'" --lockstep --report /nonexistent/dir/r.json
expect bad_seed "--seed: expected an integer, got 'x'" --seed x --lockstep
printf '{"format":"bipedlab-imu-calibration","version":1,"gyro":{"bias_rad_s":[1,2]}}' >"$TMP/badcal.json"
expect bad_calibration "badcal.json: gyro.bias_rad_s: expected an array of 3 numbers, got an array of 2" --calibration "$TMP/badcal.json" --port 0 --duration 1
# the calibration procedure writes a file the resident then loads
"$BIN" --calibrate "$TMP/cal.json" --quiet >/dev/null 2>&1 || { echo "FAIL --calibrate"; fails=$((fails+1)); }
"$BIN" --calibration "$TMP/cal.json" --port 0 --duration 0.5 --quiet >/dev/null 2>&1 || { echo "FAIL loading the calibration"; fails=$((fails+1)); }
# a short gait run reports the shared keys
"$BIN" --backend sim --mode gait --duration 2 --lockstep --seed 3 --json --quiet >"$TMP/g.out" 2>/dev/null || { echo "FAIL gait run"; fails=$((fails+1)); }
for key in distance_m speed_cm_s falls duration_s wall_seconds realtime_factor; do
  tail -1 "$TMP/g.out" | grep -q "\"$key\"" || { echo "FAIL gait report lacks $key"; fails=$((fails+1)); }
done
# a good run still works, and --json prints the report as the last line
"$BIN" --describe --json --report "$TMP/r.json" >"$TMP/out" 2>/dev/null || { echo "FAIL good run"; fails=$((fails+1)); }
tail -1 "$TMP/out" | grep -q '"robot_hash"' || { echo "FAIL --json last line"; fails=$((fails+1)); }
grep -q '"robot_hash"' "$TMP/r.json" || { echo "FAIL --report file"; fails=$((fails+1)); }
exit $fails
