#!/usr/bin/env bash
# fuzz/run.sh [SECONDS] - build the libFuzzer harnesses with clang
# (-fsanitize=fuzzer,address,undefined) against the core's sources and run
# each for SECONDS (default 60).  New inputs go to out/fuzz/<name>/corpus
# (the repo's fuzz/corpus/<name>/ is read as the seed, never written);
# crashes to out/fuzz/<name>/crash-*.  Prints one line per harness with the
# executions and the crash count; exits non-zero if any harness crashed.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-60}
CLANG=${CLANG:-clang}
B=${FUZZ_BUILD:-build/fuzz}
O=${FUZZ_OUT:-out/fuzz}
mkdir -p "$B" "$O"
# glibc defines CMPLX only for GCC >= 4.7; clang has the same builtin.
BASE=(-std=c11 -g -O1 -fno-omit-frame-pointer -D_GNU_SOURCE -Iinclude
      '-DCMPLX(x,y)=__builtin_complex((double)(x),(double)(y))'
      -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
# The harnesses build warning-free under clang; the core is held to the
# project's warnings by gcc (make), not here.
STRICT=(-Wall -Wextra -Werror -Wconversion -Wsign-conversion -Wshadow
        -Wstrict-prototypes -Wmissing-prototypes)
mkdir -p "$B/core"
CORE_OBJ=()
for src in src/core/*.c; do
	obj=$B/core/$(basename "$src" .c).o
	"$CLANG" "${BASE[@]}" -w -c "$src" -o "$obj"
	CORE_OBJ+=("$obj")
done
status=0
for name in can_decode config; do
	bin=$B/fuzz_$name
	"$CLANG" "${BASE[@]}" "${STRICT[@]}" -fsanitize=fuzzer "fuzz/fuzz_$name.c" \
		"${CORE_OBJ[@]}" -lm -o "$bin"
	mkdir -p "$O/$name/corpus"
	log=$O/$name/fuzz.log
	rc=0
	UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
	"$bin" -max_total_time="$SECONDS_EACH" -print_final_stats=1 -timeout=10 \
		-rss_limit_mb=2048 -artifact_prefix="$O/$name/" -dict=fuzz/$name.dict \
		"$O/$name/corpus" "fuzz/corpus/$name" >"$log" 2>&1 || rc=$?
	execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
	cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
	crashes=$(find "$O/$name" -maxdepth 1 \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
		-o -name 'oom-*' \) | wc -l)
	printf 'fuzz: %-10s %s s, %s executions, coverage %s, corpus %s, crashes %s (exit %s)\n' \
		"$name" "$SECONDS_EACH" "${execs:-?}" "${cov:-?}" \
		"$(find "$O/$name/corpus" "fuzz/corpus/$name" -type f | wc -l)" "$crashes" "$rc"
	if [ "$rc" -ne 0 ] || [ "$crashes" -ne 0 ]; then
		status=1
		tail -n 40 "$log"
	fi
done
exit "$status"
