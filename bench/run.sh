#!/usr/bin/env bash
# bench/run.sh BUILD OUTDIR - what `make bench` runs once the programs are
# built: the native parts on this host, the vcan parts in one guest of
# scripts/vcan-run.sh, then bench/report.py (table on stdout, bench.json).
# See docs/bench.md.  Figures are reported, never asserted: a part that
# fails is named in the table as missing and the run goes on.
set -uo pipefail
BUILD=${1:?BUILD}
OUT=${2:?OUTDIR}
GUEST_S=${BENCH_GUEST_S:-10}
CG_CYCLES=${BENCH_CG_CYCLES:-10000}
NATIVE=$OUT/native
GUEST=$OUT/guest

log() { printf 'bench: %s\n' "$*" >&2; }
now_s() { date +%s.%N; }
PHASES=()
phase_end() { PHASES+=("\"$1\":$(awk -v a="$2" -v b="$(now_s)" 'BEGIN{printf "%.1f", b-a}')"); }

T0=$(now_s)
rm -rf "$NATIVE" "$GUEST"
mkdir -p "$NATIVE/callgrind" "$GUEST"

{
	printf '{"kernel":"%s","arch":"%s","cpus":%s,' "$(uname -r)" "$(uname -m)" "$(nproc)"
	printf '"cpu_model":"%s","cc":"%s","valgrind":"%s","git":"%s"}\n' \
		"$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)" \
		"$("${CC:-gcc}" --version 2>/dev/null | head -1)" \
		"$(valgrind --version 2>/dev/null)" \
		"$(git rev-parse --short HEAD 2>/dev/null)$(git diff --quiet HEAD 2>/dev/null || echo '+dirty')"
} >"$NATIVE/env.json"

t=$(now_s)
log "bus load (computed from the codec's table)"
"$BUILD/bench/busload" >"$NATIVE/busload.json" || log "busload failed"
phase_end busload "$t"

t=$(now_s)
log "compute per cycle, native: ns (median of 7 interleaved runs)"
"$BUILD/bench/cycle" time --runs 7 --run-ms 60 >"$NATIVE/cycle.json" || log "cycle time failed"
phase_end cycle_ns "$t"

t=$(now_s)
log "compute per cycle: callgrind, $CG_CYCLES cycles per measurement"
if command -v valgrind >/dev/null 2>&1; then
	valgrind --tool=callgrind --callgrind-out-file="$NATIVE/callgrind/cg.out" \
		"$BUILD/bench/cycle" count --cycles "$CG_CYCLES" \
		>"$NATIVE/callgrind/count.json" 2>"$NATIVE/callgrind/valgrind.log" ||
		log "callgrind run failed (see $NATIVE/callgrind/valgrind.log)"
else
	log "valgrind not installed: no instruction counts (bench/tools.sh installs it)"
fi
phase_end callgrind "$t"

t=$(now_s)
if [ "${BENCH_NO_GUEST:-0}" = 1 ]; then
	log "BENCH_NO_GUEST=1: no loop timing, no latency"
else
	log "loop timing and latency on vcan (scripts/vcan-run.sh), ${GUEST_S}s per lateness run"
	scripts/vcan-run.sh --timeout 420 -- bench/guest.sh "$BUILD" "$GUEST" "$GUEST_S" ||
		log "the vcan part failed (exit $?): its figures are missing"
fi
phase_end guest "$t"

phase_end total_before_report "$T0"
printf '{%s}\n' "$(IFS=,; echo "${PHASES[*]}")" >"$OUT/phases.json"
python3 bench/report.py "$OUT"
