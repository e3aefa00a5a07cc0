#!/usr/bin/env bash
# callgrind_keyframe.sh: the CPU-independent cost of the VIO back end's per-keyframe update,
# in instructions executed (callgrind's Ir) per keyframe.
#
# It runs canopy_bench_vio (bench/bench_vio.cc: a simulated sequence replayed through the
# back end) under valgrind --tool=callgrind with collection off at start and toggled on
# only inside canopy::vio::Backend::processKeyframe (vio/backend/backend.cc), so that the
# simulation, the file reading and the replay loop around the back end are not counted.
# The total Ir of the callgrind output divided by the bench's "keyframes" gives one JSON line:
#   {"bench":"callgrind_keyframe","instructions_per_keyframe":N,"keyframes":K,
#    "duration_s":S,"git":"<short hash of the repo's HEAD, -dirty with local changes>"}
# Unlike wall time, the figure does not move with the machine's load or clock, so two commits
# can be compared on a shared machine. It repeats to the instruction from run to run for a
# given binary, config and seed (the bench's default seed is 7); anything that moves heap
# addresses (a longer path, another environment) can shift it by about 0.01%, since the
# solver breaks some ties by address, so treat differences below 0.1% as noise.
#
#   tools/callgrind_keyframe.sh [--build-dir DIR] [--duration S] [--keep FILE] [-- BENCH_ARGS...]
#     --build-dir DIR  build tree holding bin/canopy_bench_vio (default build/release, relative
#                      to the repo root)
#     --duration S     simulated seconds (default 20)
#     --keep FILE      also keep the callgrind output as FILE (for callgrind_annotate)
#     BENCH_ARGS       passed to the bench as they are, e.g. -- --config config/x.yaml --seed 3
# Needs valgrind. Under callgrind the bench runs about 50 times slower than natively. Exit
# status: 0 on success, 1 when a tool, the binary or the result is missing, 2 on a bad option.
set -euo pipefail

# The back end's per-keyframe update. The trailing ")" keeps out GCC's
# "processKeyframe(...) [clone .cold]" part, whose entry would toggle collection off again.
readonly kToggle='*vio::Backend::processKeyframe(*)'

die() {
  echo "callgrind_keyframe.sh: $*" >&2
  exit 1
}

usage() {
  sed -n '/^#   tools/,/^# status/p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=build/release
duration=20
keep=""
bench_args=()
while (($# > 0)); do
  case "$1" in
    --build-dir) (($# >= 2)) || usage; build_dir=$2; shift 2 ;;
    --duration) (($# >= 2)) || usage; duration=$2; shift 2 ;;
    --keep) (($# >= 2)) || usage; keep=$2; shift 2 ;;
    --) shift; bench_args=("$@"); break ;;
    -h | --help) usage ;;
    *) echo "callgrind_keyframe.sh: unknown option $1" >&2; usage ;;
  esac
done
[[ "$duration" =~ ^([1-9][0-9]*|0)([.][0-9]+)?$ ]] || die "--duration wants a number of seconds, got '$duration'"
[[ "$build_dir" = /* ]] || build_dir="$repo_root/$build_dir"

command -v valgrind >/dev/null || die "valgrind not found (apt-get install valgrind)"
bench="$build_dir/bin/canopy_bench_vio"
[[ -x "$bench" ]] ||
  die "$bench not found; build it: ninja -C $build_dir canopy_bench_vio (needs -DCANOPY_BUILD_BENCHMARKS=ON)"

work=$(mktemp -d "${TMPDIR:-/tmp}/callgrind_keyframe.XXXXXX")
trap 'rm -rf "$work"' EXIT
out="$work/callgrind.out"

# The bench's own output (JSON lines) goes to a file; valgrind's log to another. TMPDIR
# points into the work folder: the bench writes its simulated sequence under the temporary
# directory, named by the seed only, and two runs at once must not share it.
if ! TMPDIR="$work" valgrind --tool=callgrind --collect-atstart=no --toggle-collect="$kToggle" \
  --callgrind-out-file="$out" --log-file="$work/valgrind.log" \
  "$bench" --duration "$duration" ${bench_args[@]+"${bench_args[@]}"} >"$work/bench.jsonl"; then
  cat "$work/valgrind.log" >&2
  die "the bench failed under valgrind (its output: $(cat "$work/bench.jsonl"))"
fi

# "totals:" holds the events collected over the whole run (only Ir is collected by default).
total_ir=$(awk '/^totals:/ {print $2}' "$out")
[[ -n "$total_ir" && "$total_ir" != 0 ]] ||
  die "no instructions collected: '$kToggle' matched no function that ran (renamed?)"
keyframes=$(grep -o '"keyframes": *[0-9]*' "$work/bench.jsonl" | grep -o '[0-9]*$' || true)
[[ -n "$keyframes" && "$keyframes" != 0 ]] || die "no \"keyframes\" in the bench's output"

git_hash=$(git -C "$repo_root" rev-parse --short HEAD 2>/dev/null || echo unknown)
if [[ "$git_hash" != unknown && -n "$(git -C "$repo_root" status --porcelain --untracked-files=no)" ]]; then
  git_hash="$git_hash-dirty"
fi
[[ -z "$keep" ]] || cp "$out" "$keep"

awk -v ir="$total_ir" -v k="$keyframes" -v d="$duration" -v g="$git_hash" 'BEGIN {
  printf "{\"bench\":\"callgrind_keyframe\",\"instructions_per_keyframe\":%.0f,\"keyframes\":%d,", ir / k, k
  printf "\"duration_s\":%s,\"git\":\"%s\"}\n", d, g
}'
