# tests/vcan/lib.sh - what every tests/vcan/guest_*.sh starts with (sourced):
#   . "$(dirname "$0")/lib.sh"
# strict mode; BUILD (build) and OUT (out/vcan-test/<script name>, made);
# PY, the Python the checks run with (GYR_PYTHON, else /usr/bin/python3;
# the checks are tests/vcan/summary.py's); and the helpers below.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/$(basename "$0" .sh)}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"

# $(rt PRIO) CMD...: CMD at SCHED_FIFO PRIO where that is permitted, else
# at normal priority.
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }

# wait_line FILE REGEX [TIMEOUT_S]: poll FILE (every 50 ms) until a line
# matches the extended REGEX; 0, or 1 after TIMEOUT_S (10) with a message.
wait_line() {
	local file=$1 re=$2 t=${3:-10} i n
	n=$(awk -v t="$t" 'BEGIN { printf "%d", t * 20 }')
	for ((i = 0; i < n; i++)); do
		grep -Eq -- "$re" "$file" 2>/dev/null && return 0
		sleep 0.05
	done
	echo "wait_line: no line matching '$re' in $file after ${t} s" >&2
	return 1
}

# wait_gyrod FILE [TIMEOUT_S]: gyrod's start line in its stderr FILE
# ("gyrod VERSION: MODE mode at RATE Hz on IFACE..."), printed once the CAN
# socket, LCM and the real-time options are set up, just before the cycle.
wait_gyrod() {
	wait_line "$1" '^gyrod [^ ]+: (timer|sync) mode at ' "${2:-10}"
}
