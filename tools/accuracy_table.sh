#!/usr/bin/env bash
# accuracy_table.sh: the fixed-lag back end against the full-batch optimum of the same factors,
# per EuRoC trajectory of ../shared/data and per back-end configuration, as one markdown table
# (issue 16's ablation and the README's whole-sequence table).
#
# For each trajectory and each NAME=CONFIG it runs canopy_bench_vio (bench/bench_vio.cc) along the
# ground truth of ../shared/data/openvins_euroc_mav/ with stereo tracks simulated from it, either
# with a simulated IMU (the datasheet noise) or with the IMU as recorded
# (../shared/data/euroc_real_imu/, six of the eight sequences), in batch mode: the fixed-lag
# estimate per keyframe and the batch optimum of the same factors, the pose NEES and the bias
# check every 5th keyframe. One row per run:
#   | sequence | IMU | config | keyframes | ATE fixed-lag / smoothed / batch m | ratio | smoothed
#     ratio | NEES/dof | biases within 2σ (acc / gyro) | p50 / p99 ms |
# where fixed-lag is each keyframe's estimate when it was new (what a front end gets) and
# smoothed its last one before it left the window: the gap between the two is what the
# future measurements in the window add, the gap between smoothed and batch is what the
# fixed-lag approximation (marginalization, linearization points) loses.
# then per config the mean and worst ratios and the mean NEES/dof. The bench's JSON lines
# are kept in OUT/<sequence>.<imu>.<name>.json.
#
#   tools/accuracy_table.sh [--build-dir DIR] [--data DIR] [--duration S] [--seed N]
#                           [--imu simulated|recorded] [--sequences "V1_02 V2_01 ..."]
#                           [--max-track-length N] [--window config|full] [--out DIR]
#                           NAME=CONFIG...
#     --build-dir DIR   tree holding bin/canopy_bench_vio (default build/release)
#     --data DIR        the shared data (default ../shared/data beside the repo)
#     --duration S      seconds of each sequence from its first frame (default 30)
#     --seed N          simulator seed (default 1)
#     --imu KIND        simulated (default) or recorded (the config should then be one for the
#                       real IMU, e.g. config/backend/euroc_real.yaml)
#     --sequences LIST  default: all eight (simulated) or the six with a recording (recorded)
#     --max-track-length N  the simulator's track length limit (0: tracks live while visible)
#     --window full     every keyframe stays in the window (no marginalization): the online
#                       estimate is then the causal optimum the fixed-lag one approximates
#     --out DIR         where the JSON lines go (default a fresh temporary directory)
# Latency figures move with the machine's load; the accuracy figures do not.
# Exit status: 0 when every run succeeded, 1 when one failed (its row says so), 2 on bad usage.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="build/release"
data_dir="$ROOT/../shared/data"
duration=30
seed=1
imu=simulated
sequences=""
track_length=""
window=config
out=""
configs=()

usage() {
  sed -n '/^#   tools/,/^# Latency/p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

while [[ $# -gt 0 ]]; do
  case "$1" in
    --build-dir) build_dir="${2:?}"; shift 2 ;;
    --data) data_dir="${2:?}"; shift 2 ;;
    --duration) duration="${2:?}"; shift 2 ;;
    --seed) seed="${2:?}"; shift 2 ;;
    --imu) imu="${2:?}"; shift 2 ;;
    --sequences) sequences="${2:?}"; shift 2 ;;
    --max-track-length) track_length="${2:?}"; shift 2 ;;
    --window) window="${2:?}"; shift 2 ;;
    --out) out="${2:?}"; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "accuracy_table.sh: unknown option $1" >&2; usage ;;
    *=*) configs+=("$1"); shift ;;
    *) echo "accuracy_table.sh: '$1' is not NAME=CONFIG" >&2; usage ;;
  esac
done
[[ ${#configs[@]} -gt 0 ]] || { echo "accuracy_table.sh: no NAME=CONFIG given" >&2; usage; }
[[ "$imu" == simulated || "$imu" == recorded ]] || {
  echo "accuracy_table.sh: --imu is simulated or recorded, not '$imu'" >&2; usage; }
[[ "$build_dir" = /* ]] || build_dir="$ROOT/$build_dir"
bench="$build_dir/bin/canopy_bench_vio"
[[ -x "$bench" ]] || { echo "accuracy_table.sh: $bench is not built" >&2; exit 1; }
for c in "${configs[@]}"; do
  [[ -f "${c#*=}" ]] || { echo "accuracy_table.sh: config ${c#*=} (of ${c%%=*}) not found" >&2; exit 2; }
done

# Ground truth per sequence: ASL's state csv where openvins_euroc_mav has it (positions,
# velocities, biases), else its TUM poses (MH_*: poses only, zero initial biases).
truth_of() {
  local s="$1" f
  for f in "$data_dir/openvins_euroc_mav/$s"_*.csv "$data_dir/openvins_euroc_mav/$s"_*.txt; do
    [[ -f "$f" && "$f" != *_original.txt ]] && { echo "$f"; return 0; }
  done
  return 1
}
recorded_imu_of() {
  local f
  for f in "$data_dir/euroc_real_imu/$1"_*_imu0.csv; do [[ -f "$f" ]] && { echo "$f"; return 0; }; done
  return 1
}
if [[ -z "$sequences" ]]; then
  if [[ "$imu" == recorded ]]; then
    sequences="MH_03 V1_01 V1_02 V1_03 V2_01 V2_02"
  else
    sequences="MH_01 MH_02 MH_03 V1_01 V1_02 V1_03 V2_01 V2_02"
  fi
fi
[[ -n "$out" ]] || out="$(mktemp -d -t canopy_accuracy.XXXXXX)"
mkdir -p "$out"

# field JSON_LINE NAME: the value of one top-level field of a flat JSON line.
field() { sed -n "s/.*\"$2\": *\([^,}]*\).*/\1/p" <<<"$1" | tr -d '"'; }

echo "| sequence | IMU | config | keyframes | ATE fixed-lag / smoothed / batch m | ratio | smoothed ratio | NEES/dof | biases within 2σ (acc / gyro) | p50 / p99 ms |"
echo "|---|---|---|---|---|---|---|---|---|---|"
failed=0
declare -A sum_ratio sum_sratio sum_nees worst n_runs
for s in $sequences; do
  truth="$(truth_of "$s")" || { echo "accuracy_table.sh: no ground truth for $s in $data_dir" >&2; failed=1; continue; }
  imu_args=()
  if [[ "$imu" == recorded ]]; then
    rec="$(recorded_imu_of "$s")" || { echo "accuracy_table.sh: no recorded IMU for $s" >&2; failed=1; continue; }
    imu_args=(--imu "$rec")
  fi
  for c in "${configs[@]}"; do
    name="${c%%=*}" cfg="${c#*=}"
    json="$out/$s.$imu.$name.json"
    args=(--groundtruth "$truth" "${imu_args[@]}" --config "$cfg" --duration "$duration"
          --seed "$seed" --mode batch --nees-every 5 --window "$window")
    [[ -n "$track_length" ]] && args+=(--max-track-length "$track_length")
    if ! "$bench" "${args[@]}" >"$json" 2>"$json.err"; then
      echo "| $s | $imu | $name | failed: $(tail -n 1 "$json.err") | | | | | | |"
      failed=1
      continue
    fi
    line="$(grep '"bench": "vio_replay"' "$json" | tail -n 1)"
    kf="$(field "$line" keyframes)" fl="$(field "$line" ate_rmse_m)" bt="$(field "$line" batch_ate_rmse_m)"
    sm="$(field "$line" smoothed_ate_rmse_m)"
    nees="$(field "$line" pose_nees_per_dof)"
    ba="$(field "$line" bias_acc_within_2sigma)" bg="$(field "$line" bias_gyro_within_2sigma)"
    p50="$(field "$line" keyframe_ms_p50)" p99="$(field "$line" keyframe_ms_p99)"
    ratio="$(awk -v a="$fl" -v b="$bt" 'BEGIN { printf "%.2f", (b > 0 ? a / b : 0) }')"
    sratio="$(awk -v a="$sm" -v b="$bt" 'BEGIN { printf "%.2f", (b > 0 ? a / b : 0) }')"
    # (the bench says -1 where there is no bias reference: a poses-only ground truth)
    biases="$(awk -v a="$ba" -v g="$bg" 'BEGIN { if (a < 0) print "no reference"; else printf "%.2f / %.2f", a, g }')"
    printf '| %s | %s | %s | %s | %.4f / %.4f / %.4f | %s | %s | %.2f | %s | %.1f / %.1f |\n' \
      "$s" "$imu" "$name" "$kf" "$fl" "$sm" "$bt" "$ratio" "$sratio" "$nees" "$biases" "$p50" "$p99"
    sum_ratio[$name]="$(awk -v a="${sum_ratio[$name]:-0}" -v r="$ratio" 'BEGIN { print a + r }')"
    sum_sratio[$name]="$(awk -v a="${sum_sratio[$name]:-0}" -v r="$sratio" 'BEGIN { print a + r }')"
    sum_nees[$name]="$(awk -v a="${sum_nees[$name]:-0}" -v r="$nees" 'BEGIN { print a + r }')"
    worst[$name]="$(awk -v a="${worst[$name]:-0}" -v r="$ratio" 'BEGIN { print (r > a ? r : a) }')"
    n_runs[$name]=$(( ${n_runs[$name]:-0} + 1 ))
  done
done
echo
echo "| config | runs | mean ratio | worst ratio | mean smoothed ratio | mean NEES/dof |"
echo "|---|---|---|---|---|---|"
for c in "${configs[@]}"; do
  name="${c%%=*}"
  n="${n_runs[$name]:-0}"
  [[ "$n" -gt 0 ]] || { echo "| $name | 0 | | | | |"; continue; }
  awk -v name="$name" -v n="$n" -v r="${sum_ratio[$name]}" -v w="${worst[$name]}" \
      -v sr="${sum_sratio[$name]}" -v e="${sum_nees[$name]}" \
      'BEGIN { printf "| %s | %d | %.3f | %.2f | %.3f | %.2f |\n", name, n, r / n, w, sr / n, e / n }'
done
echo
echo "(JSON lines in $out)"
exit "$failed"
