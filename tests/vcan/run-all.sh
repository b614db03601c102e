#!/usr/bin/env bash
# Run every tests/vcan/guest_*.sh where vcan0 is up (inside scripts/vcan-run.sh).
# usage: tests/vcan/run-all.sh BUILD_DIR
set -u
cd "$(dirname "$0")/../.."
BUILD=${1:-build}
export BUILD
export OUT_ROOT=${OUT_ROOT:-out/vcan-test}
mkdir -p "$OUT_ROOT"
passed=0 failed=0
for t in tests/vcan/guest_*.sh; do
	name=$(basename "$t" .sh)
	start=$(date +%s%N)
	OUT="$OUT_ROOT/$name" bash "$t" >"$OUT_ROOT/$name.log" 2>&1
	rc=$?
	# A test leaves nothing running: a stray sender or publisher would be
	# in the next test's bus and logs.  What is left fails the test that
	# left it, and is stopped.
	left=""
	for p in gyrod gyrosim lcm-logger candump cangen Xvfb java; do
		l=$(pgrep -a -x "$p" || true)
		if [ -n "$l" ]; then
			left+="$l"$'\n'
			pkill -KILL -x "$p" || true
		fi
	done
	if [ -n "$left" ]; then
		{ echo "$name: left running after it ended:"; printf '%s' "$left" | sed 's/^/  /'; } \
			>>"$OUT_ROOT/$name.log"
		sleep 0.2
		rc=1
	fi
	if [ "$rc" -eq 0 ]; then
		passed=$((passed + 1))
		printf 'ok:   %s (%d ms)\n' "$name" $((($(date +%s%N) - start) / 1000000))
	else
		failed=$((failed + 1))
		cat "$OUT_ROOT/$name.log"
		echo "FAIL: $name"
	fi
	grep '^result:' "$OUT_ROOT/$name.log" | sed 's/^/      /' || true
done
echo "vcan: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
