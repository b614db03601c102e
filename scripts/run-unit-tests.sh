#!/usr/bin/env bash
# Run each cmocka test binary given, from the repo root; print a total line.
# Exit non-zero if any binary fails.  GYR_TEST_RUNNER (e.g. qemu-aarch64 ...)
# runs binaries built for another CPU.
set -u
cd "$(dirname "$0")/.."
passed=0 failed=0 bad=0
for t in "$@"; do
	log=$(mktemp)
	# shellcheck disable=SC2086
	# a bound, so that a test stalled (e.g. under qemu-user) fails, not hangs
	if timeout -k 5 "${GYR_TEST_TIMEOUT:-300}" ${GYR_TEST_RUNNER:-} "$t" >"$log" 2>&1; then
		rc=0
	else
		rc=$?
	fi
	p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test(s)\./\1/p' "$log" | tail -n 1)
	f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test(s), listed below:/\1/p' "$log" | tail -n 1)
	passed=$((passed + ${p:-0}))
	failed=$((failed + ${f:-0}))
	if [ "$rc" -ne 0 ]; then
		bad=$((bad + 1))
		[ -n "$f" ] || failed=$((failed + 1))
		cat "$log"
		echo "FAIL: $t (exit $rc)"
	else
		echo "ok:   $t (${p:-0} tests)"
	fi
	rm -f "$log"
done
echo "unit: $passed passed, $failed failed"
[ "$bad" -eq 0 ]
