#!/usr/bin/env bash
# bipedlab-resident --describe --urdf writes a URDF that ROS's check_urdf (liburdfdom-tools)
# accepts: the robot, its root link and the tree of all links
set -u
BIN="$1"; CHECK_URDF="$2"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
"$BIN" --describe --urdf "$TMP/bioloid.urdf" --json >"$TMP/report" 2>/dev/null || { echo "FAIL describe"; exit 1; }
grep -q '"urdf_links":' "$TMP/report" || { echo "FAIL: no urdf_links in the report"; exit 1; }
"$CHECK_URDF" "$TMP/bioloid.urdf" >"$TMP/out" 2>&1 || { cat "$TMP/out"; echo "FAIL: check_urdf rejects the URDF"; exit 1; }
for want in "robot name is: bioloid" "root Link: torso has 5 child(ren)" "l_shoulder" \
            "r_forearm" "r_sole" "imu"; do
  grep -qF "$want" "$TMP/out" || { cat "$TMP/out"; echo "FAIL: check_urdf output lacks '$want'"; exit 1; }
done
echo "ok: check_urdf accepts the URDF ($(grep -c 'child(' "$TMP/out") links under the root)"
