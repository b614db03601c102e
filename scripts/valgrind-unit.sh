#!/usr/bin/env bash
# The unit tests and the programs' offline commands under valgrind memcheck:
# no error, no definite or indirect leak (tests/valgrind.supp: liblcm's one).
# usage: scripts/valgrind-unit.sh BUILD_DIR
set -u
cd "$(dirname "$0")/.."
B=${1:-build}
VG=(valgrind -q --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=3
	--suppressions=tests/valgrind.supp)
passed=0 failed=0
run() {
	local log
	log=$(mktemp)
	if "${VG[@]}" "$@" >/dev/null 2>"$log"; then
		passed=$((passed + 1))
	else
		failed=$((failed + 1))
		cat "$log"
		echo "FAIL (memcheck): $*"
	fi
	rm -f "$log"
}
# test_ring is left out: its million messages between two threads take
# valgrind, which runs one thread at a time, over ten minutes; the ring
# allocates nothing, and it runs under ASan+UBSan (make san-test).
# test_can writes its vectors into this build (as make unit has it)
export GYR_CAN_VECTORS="$B/tests/can_vectors.txt" GYR_CAN_DBC_GENERATED="$B/tests/gyrod.dbc.generated"
for t in "$B"/tests/test_*; do
	[ -x "$t" ] && [ "${t##*/}" != test_ring ] && run "$t"
done
run "$B/gyrod" --check-config etc/gyrod.ini
run "$B/gyrod" --version
run "$B/gyroctl" gains --rate 1000
run "$B/gyroctl" simulate --scenario paper --rate 1000 --delay 1
run "$B/gyroctl" dbc
echo "valgrind: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
