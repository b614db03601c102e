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
	if OUT="$OUT_ROOT/$name" bash "$t" >"$OUT_ROOT/$name.log" 2>&1; then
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
