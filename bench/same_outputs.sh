#!/usr/bin/env bash
# Checks that this build writes the same bytes as a baseline executable on
# the shared binary logs, ULog, DataFlash, ROS 1 bags and MCAP (issue 17:
# readers that read files in blocks must not
# change a single output): inspect, psd, psd --sliding, calibrate -o and
# --stats-out, and detect with the config calibrated on the same log, each
# compared on its output file (but for calibrate's created_utc) and on its
# standard output and error (detect and --stats-out at the defaults also
# with -v, the readers' notes); and detect, --stats-out, psd and psd
# --sliding with the IMU channel off (--imu-topic none), where the selection
# streams; and detect at the defaults with a config without an imu block.
# Usage: bench/same_outputs.sh BASELINE_LOSTPLOT [BUILD_DIR] [DATA_DIR]
#   (DATA_DIR defaults to ../shared/data beside the repository.)
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
baseline=${1:?usage: bench/same_outputs.sh BASELINE_LOSTPLOT [BUILD_DIR] [DATA_DIR]}
build=${2:-$root/build}
data=${3:-$root/../shared/data}
candidate=$build/apps/lostplot
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
same=0 differ=0
# Runs "$@" with both executables (OUT in the arguments is the output file)
# and compares output, stdout+stderr and exit code.
compare() {
  local label=$1 && shift
  local b=() c=()
  for a in "$@"; do b+=("${a//OUT/$work/base.out}"); c+=("${a//OUT/$work/this.out}"); done
  rm -f "$work/base.out" "$work/this.out"
  "$baseline" "${b[@]}" >"$work/base.log" 2>&1; local rb=$?
  "$candidate" "${c[@]}" >"$work/this.log" 2>&1; local rc=$?
  # The calibration's creation time is the one field allowed to differ.
  [[ -e $work/base.out ]] && sed -i '/created_utc:/d' "$work/base.out"
  [[ -e $work/this.out ]] && sed -i '/created_utc:/d' "$work/this.out"
  sed -i "s#$work/base.out#OUT#g" "$work/base.log"
  sed -i "s#$work/this.out#OUT#g" "$work/this.log"
  # Why a log is read whole (-v) may differ: the baseline streams less.
  sed -i '/: read whole, not in chunks (/d' "$work/base.log" "$work/this.log"
  if [[ $rb == "$rc" ]] && cmp -s "$work/base.log" "$work/this.log" &&
     { [[ ! -e $work/base.out ]] || cmp -s "$work/base.out" "$work/this.out"; }; then
    same=$((same + 1))
  else
    differ=$((differ + 1))
    echo "DIFFERENT: $label (exit $rb vs $rc)"
    diff "$work/base.log" "$work/this.log" | head -5
  fi
}
while IFS= read -r log; do
  name=${log#"$data"/}
  compare "inspect $name" inspect "$log"
  compare "inspect --json $name" inspect --json "$log"
  compare "psd $name" psd "$log" -o OUT
  compare "psd --sliding $name" psd --sliding "$log" -o OUT
  compare "calibrate --stats-out $name" calibrate "$log" --stats-out OUT
  compare "calibrate -o $name" calibrate "$log" -o OUT
  if "$candidate" calibrate -q "$log" -o "$work/config.yaml" >/dev/null 2>&1; then
    compare "detect $name" detect "$log" --config "$work/config.yaml" -o OUT
    compare "detect -v $name" detect -v "$log" --config "$work/config.yaml" -o OUT
  fi
  # At the defaults with -v (the IMU channel's notes; where it goes off the
  # selection streams, readers/STREAMING.md).
  compare "calibrate -v --stats-out $name" calibrate -v "$log" --stats-out OUT
  # The IMU channel off: the selection streams (readers/STREAMING.md); -v
  # also shows the readers' notes (the candidate's "read whole" line, with
  # its reason, is the one line allowed to differ there).
  compare "calibrate --stats-out --imu-topic none $name" calibrate "$log" --imu-topic none \
    --stats-out OUT
  compare "psd --imu-topic none $name" psd "$log" --imu-topic none -o OUT
  compare "psd --sliding --imu-topic none $name" psd --sliding "$log" --imu-topic none -o OUT
  if "$candidate" calibrate -q "$log" --imu-topic none -o "$work/config.yaml" >/dev/null 2>&1; then
    compare "detect --imu-topic none $name" detect "$log" --imu-topic none \
      --config "$work/config.yaml" -o OUT
    compare "detect -v --imu-topic none $name" detect -v "$log" --imu-topic none \
      --config "$work/config.yaml" -o OUT
    # At the defaults with that config (no imu block): a log whose IMU
    # channel stays on streams too, its last pass checking every interval.
    compare "detect -v, config without imu block, $name" detect -v "$log" \
      --config "$work/config.yaml" -o OUT
  fi
done < <(find "$data" -type f \( -name '*.ulg' -o -name '*.BIN' -o -name '*.bin' -o -name '*.bag' -o -name '*.mcap' \) | sort)
echo "same: $same, different: $differ"
[[ $differ == 0 ]]
