#!/usr/bin/env bash
# Line and branch coverage of the sources under DIR (src/core) from the
# .gcda files a coverage build's tests left in BUILD/obj/DIR (make coverage).
# Prints one line per file, then the total; branches are gcov's "taken at
# least once".  Exit non-zero if a file has no data.
#   usage: scripts/coverage.sh BUILD DIR
set -eu
build=$1 dir=$2
cd "$(dirname "$0")/.."
obj=$build/obj/$dir
[ -d "$obj" ] || { echo "coverage: no $obj (make coverage builds it)" >&2; exit 1; }
obj=$(cd "$obj" && pwd) # gcov runs in a scratch folder
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-22s %8s %8s %9s %8s\n' file lines 'line %' branches 'branch %'
tl=0 tlc=0 tb=0 tbc=0 missing=0
for src in "$dir"/*.c; do
	base=$(basename "$src" .c)
	if [ ! -f "$obj/$base.gcda" ]; then
		echo "$src: no coverage data in $obj (did the tests run?)" >&2
		missing=1
		continue
	fi
	# -n: no .gcov files; the summary of the source itself is the block
	# after its "File '...'" line
	out=$(cd "$tmp" && gcov -b -n -o "$obj" "$OLDPWD/$src" 2>/dev/null |
	      awk -v f="'$src'" '$0 ~ "^File" {on = index($0, f) > 0} on')
	read -r lp ln <<<"$(sed -n "s/^Lines executed:\([0-9.]*\)% of \([0-9]*\)/\1 \2/p" <<<"$out")"
	read -r bp bn <<<"$(sed -n "s/^Taken at least once:\([0-9.]*\)% of \([0-9]*\)/\1 \2/p" <<<"$out")"
	lp=${lp:-0} ln=${ln:-0} bp=${bp:-0} bn=${bn:-0}
	lc=$(awk -v p="$lp" -v n="$ln" 'BEGIN {printf "%d", p * n / 100 + 0.5}')
	bc=$(awk -v p="$bp" -v n="$bn" 'BEGIN {printf "%d", p * n / 100 + 0.5}')
	printf '%-22s %8s %7.1f%% %9s %7.1f%%\n' "$base.c" "$lc/$ln" "$lp" "$bc/$bn" "$bp"
	tl=$((tl + ln)) tlc=$((tlc + lc)) tb=$((tb + bn)) tbc=$((tbc + bc))
done
if [ "$tl" -eq 0 ] || [ "$tb" -eq 0 ]; then
	echo "coverage: no line or branch data for $dir" >&2
	exit 1
fi
awk -v a="$tlc" -v b="$tl" -v c="$tbc" -v d="$tb" -v dir="$dir" 'BEGIN {
	printf "%-22s %8s %7.1f%% %9s %7.1f%%\n", dir " total", a "/" b, 100 * a / b,
	       c "/" d, 100 * c / d }'
exit $missing
