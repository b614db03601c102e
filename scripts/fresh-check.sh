#!/usr/bin/env bash
# scripts/fresh-check.sh -- the README's two commands on a new Debian 12 machine.
#
# Builds a minimal Debian 12 root with debootstrap (variant minbase: nothing
# but what dpkg and apt need), clones the committed tree into it, and runs
# the README's first code block, command by command, chrooted, as root, with
# nothing else installed.  A package that the project needs and does not
# install itself makes this fail, however the developer's machine is set up.
# What a new machine has that is not a package comes along: the machine's
# own CA certificates (/usr/local/share/ca-certificates: a TLS-inspecting
# proxy's, where the machine sits behind one), /etc/pip.conf, and DNS.
#
# Usage: scripts/fresh-check.sh [--rev REV] [--root DIR] [--keep] [--mirror URL]
#   --rev REV     commit to check (default HEAD; uncommitted changes are not seen)
#   --root DIR    where to build the root (default: a new /var/tmp/gyrod-fresh.XXXXXX);
#                 it must not exist yet
#   --keep        keep the root afterwards (default: removed on success)
#   --mirror URL  Debian mirror (default http://deb.debian.org/debian)
#   --only N      run only the README's N-th command (1 = demo, 2 = tests)
# Exit status: that of the first command that fails, 0 when all pass, 2 on a
# usage error, 125 when the root could not be built.  Times go to stderr and
# to ROOT.log, each command's output to ROOT.log.cmdN.
set -euo pipefail
PROG=fresh-check
msg() { printf '%s: %s\n' "$PROG" "$*" >&2; }
usage() { sed -n '2,20s/^# \{0,1\}//p' "$0"; }

REV=HEAD ROOT= KEEP=0 MIRROR=http://deb.debian.org/debian ONLY=
while [ $# -gt 0 ]; do
	case "$1" in
	--rev) REV=${2:?--rev needs a value}; shift 2 ;;
	--root) ROOT=${2:?--root needs a value}; shift 2 ;;
	--keep) KEEP=1; shift ;;
	--mirror) MIRROR=${2:?--mirror needs a value}; shift 2 ;;
	--only) ONLY=${2:?--only needs a value}; shift 2 ;;
	-h | --help) usage; exit 0 ;;
	*) msg "unknown argument: $1 (see --help)"; exit 2 ;;
	esac
done
[ "$(id -u)" -eq 0 ] || { msg "run as root (debootstrap and chroot need it)"; exit 2; }

REPO=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
SHA=$(git -C "$REPO" rev-parse --verify "$REV^{commit}") || { msg "no such commit: $REV"; exit 2; }
if [ "$REV" = HEAD ] && [ -n "$(git -C "$REPO" status --porcelain --untracked-files=no)" ]; then
	msg "note: uncommitted changes are not checked (HEAD is $SHA)"
fi

# The README's first fenced block: one command a line, comments stripped.
mapfile -t CMDS < <(awk '/^```/{ if (inblock) exit; inblock=1; next }
	inblock { sub(/[ \t]+#.*$/, ""); if ($0 != "") print }' "$REPO/README.md")
[ "${#CMDS[@]}" -ge 2 ] || { msg "README.md: no command block found"; exit 125; }

command -v debootstrap >/dev/null 2>&1 || {
	msg "installing debootstrap on this machine"
	DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap >/dev/null
}

if [ -z "$ROOT" ]; then
	ROOT=$(mktemp -d /var/tmp/gyrod-fresh.XXXXXX)
	rmdir "$ROOT"
fi
[ ! -e "$ROOT" ] || { msg "refusing to reuse $ROOT: it exists"; exit 2; }
LOG=$ROOT.log
now() { date +%s; }
T0=$(now)

msg "building a minimal Debian 12 root in $ROOT"
if ! debootstrap --variant=minbase bookworm "$ROOT" "$MIRROR" >"$LOG" 2>&1; then
	tail -20 "$LOG" >&2
	msg "debootstrap failed (log: $LOG)"
	exit 125
fi
cat >"$ROOT/etc/apt/sources.list" <<EOF
deb $MIRROR bookworm main
deb $MIRROR bookworm-updates main
deb ${MIRROR%/debian}/debian-security bookworm-security main
EOF
cp /etc/resolv.conf "$ROOT/etc/resolv.conf" 2>/dev/null || true
# The machine's network trust (not packages): ca-certificates, when
# install-deps brings it, adds these local CAs to the bundle.
ncert=0
if [ -d /usr/local/share/ca-certificates ]; then
	mkdir -p "$ROOT/usr/local/share/ca-certificates"
	for c in /usr/local/share/ca-certificates/*.crt; do
		[ -e "$c" ] || continue
		cp "$c" "$ROOT/usr/local/share/ca-certificates/"
		ncert=$((ncert + 1))
	done
fi
[ ! -e /etc/pip.conf ] || cp /etc/pip.conf "$ROOT/etc/pip.conf"
T_ROOT=$(($(now) - T0))
msg "root built in ${T_ROOT}s ($(du -sm "$ROOT" | cut -f1) MB, $(chroot "$ROOT" dpkg-query -W | wc -l) packages; the machine's $ncert local CA certificates)"

# The committed tree, as a new user's clone would be (no build outputs).
mkdir -p "$ROOT/src"
git clone -q --no-local "$REPO" "$ROOT/src/gyrod"
git -C "$ROOT/src/gyrod" checkout -q "$SHA"
rm -rf "$ROOT/src/gyrod/.git/hooks"

rc=0 i=0
for cmd in "${CMDS[@]}"; do
	i=$((i + 1))
	if [ -n "$ONLY" ] && [ "$ONLY" != "$i" ]; then continue; fi
	msg "[$i/${#CMDS[@]}] $cmd"
	t=$(now)
	# A private mount namespace: /proc, /sys and /dev go away with it.
	rc=0
	unshare -m --propagation private bash -c '
		set -e
		R=$1; shift
		mount -t proc proc "$R/proc"
		mount --rbind /sys "$R/sys"
		mount --rbind /dev "$R/dev"
		mount -t tmpfs tmpfs "$R/tmp"
		exec chroot "$R" /usr/bin/env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
			HOME=/root LANG=C.UTF-8 TERM=dumb bash -c "cd /src/gyrod && $1"
	' "$PROG" "$ROOT" "$cmd" >"$LOG.cmd$i" 2>&1 || rc=$?
	if [ "$rc" -eq 0 ]; then
		msg "[$i] passed in $(($(now) - t))s (output: $LOG.cmd$i)"
	else
		tail -30 "$LOG.cmd$i" >&2
		msg "[$i] FAILED (status $rc) after $(($(now) - t))s; output: $LOG.cmd$i"
		break
	fi
done
msg "total $(($(now) - T0))s (root ${T_ROOT}s)"
if [ "$rc" -eq 0 ] && [ "$KEEP" = 0 ]; then
	rm -rf --one-file-system "$ROOT"
else
	msg "root kept: $ROOT"
fi
exit "$rc"
