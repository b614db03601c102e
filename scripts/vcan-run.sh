#!/usr/bin/env bash
# scripts/vcan-run.sh -- run a command where SocketCAN vcan0 is up and LCM UDP
# multicast works on loopback.  See --help.
set -euo pipefail

PROG=vcan-run
# Bump when the layout of the kernel cache or the initramfs changes.
BUILDER_VERSION=2

usage() {
    cat <<'EOF'
Usage: scripts/vcan-run.sh [OPTIONS] -- CMD [ARGS...]

Run CMD where a SocketCAN interface vcan0 (and vcan1) is up and UDP multicast
(LCM, 239.255.76.67:7667) works on loopback only, and exit with CMD's status.

Modes
  native  Where the kernel can create vcan interfaces (`unshare -n` works and
          `ip link add vcan0 type vcan` succeeds in the new namespace, possibly
          after `modprobe vcan`): CMD runs in a fresh network namespace of its
          own holding only lo (up, multicast, route 224.0.0.0/4) and vcan0/vcan1.
          Multicast never reaches the machine's real interfaces.  Not root:
          `unshare -r -n` (a user namespace) is used.
  guest   Otherwise: CMD runs in a throwaway QEMU guest (TCG) booting Debian's
          stock linux-image-6.1.0-*-amd64 kernel from a busybox initramfs.  The
          guest chroots into the host's root file system (9p, read-only) with
          the working tree (git top level of $PWD, else $PWD) mounted read-write
          at the same path, so files CMD writes there land on the host.  /tmp,
          /var/tmp, /run, /dev/shm are private tmpfs.  Only lo and vcan0/vcan1
          exist in the guest (no network device).  CMD runs as root with a clean
          environment: PATH, HOME=/tmp, TERM, LANG, TZ, USER, CI and every
          GYR_* / GYROD_* variable; stdin is /dev/null.  Its stdout and stderr
          are streamed to this script's stdout and stderr.
  Inside either mode GYROD_VCAN_ACTIVE is set (native/guest); a nested
  vcan-run.sh then just runs CMD.

Options
  --timeout SECONDS  Time limit for the whole run, boot included (default 900).
  --cpus N           Guest CPUs (default 2; multi-threaded TCG).
  --mem MB           Guest memory in MiB (default 2048).
  --native           Force native mode (fail if vcan cannot be created).
  --guest            Force guest mode even where native mode would work.
  --rw DIR           Also share host directory DIR read-write with the guest
                     (repeatable; default: only the working tree).
  --verbose          Show the guest's boot log and the build steps.
  -h, --help         Show this help.

Exit status
  CMD's exit status; 124 when the time limit was hit; 125 when the harness
  failed (no vcan, kernel download, guest boot failure, ...), with a message
  on stderr (and the boot log for a guest that did not come up).

Environment
  GYROD_VCAN_CACHE    Cache for the kernel and initramfs (default
                      /var/cache/gyrod-vcan, or ~/.cache/gyrod-vcan when that
                      is not writable).  Never inside the repository.
  GYROD_VCAN_KERNEL   Debian kernel package to use (default: the newest
                      linux-image-6.1.0-N-amd64[-unsigned] apt-cache knows,
                      chosen once and cached).
  GYROD_VCAN_KERNEL_DEB  A local linux-image .deb to use instead of downloading.
  GYROD_VCAN_REFRESH=1  Choose the newest kernel again and rebuild the cache.
  GYROD_VCAN_BOOT_TIMEOUT  Seconds the guest may take to start CMD before it
                      is taken as hung and booted once more (default 120).
  GYROD_VCAN_APPEND, GYROD_VCAN_MACHINE  Extra kernel command line; QEMU
                      machine type (default q35).  For debugging.
  GYROD_VCAN_NO_INSTALL=1  Do not apt-get install missing host tools
                      (qemu-system-x86, busybox-static, kmod, cpio).

The first guest run downloads the kernel (~70 MB) and builds the initramfs;
later runs boot in a few seconds.  One line on stderr tells the mode used and
the boot time.
EOF
}

msg() { printf '%s: %s\n' "$PROG" "$*" >&2; }
die() { msg "error: $*"; exit 125; }
vlog() { if [ "$VERBOSE" = 1 ]; then msg "$*"; fi; }

TIMEOUT=900 CPUS=2 MEM=2048 MODE=auto VERBOSE=0
RW_DIRS=()
VCAN_IFACES="vcan0 vcan1"

while [ $# -gt 0 ]; do
    case "$1" in
        --timeout) [ $# -ge 2 ] || die "--timeout needs a value"; TIMEOUT=$2; shift 2 ;;
        --timeout=*) TIMEOUT=${1#*=}; shift ;;
        --cpus) [ $# -ge 2 ] || die "--cpus needs a value"; CPUS=$2; shift 2 ;;
        --cpus=*) CPUS=${1#*=}; shift ;;
        --mem) [ $# -ge 2 ] || die "--mem needs a value"; MEM=$2; shift 2 ;;
        --mem=*) MEM=${1#*=}; shift ;;
        --rw) [ $# -ge 2 ] || die "--rw needs a value"; RW_DIRS+=("$2"); shift 2 ;;
        --rw=*) RW_DIRS+=("${1#*=}"); shift ;;
        --native) MODE=native; shift ;;
        --guest) MODE=guest; shift ;;
        --verbose|-v) VERBOSE=1; shift ;;
        -h|--help) usage; exit 0 ;;
        --) shift; break ;;
        -*) msg "unknown option: $1 (see --help)"; exit 125 ;;
        *) break ;;
    esac
done
[ $# -gt 0 ] || { msg "no command given (see --help)"; exit 125; }
CMD=("$@")

is_uint() { case "$1" in ''|*[!0-9]*) return 1 ;; *) return 0 ;; esac; }
is_uint "$TIMEOUT" && [ "$TIMEOUT" -gt 0 ] || die "--timeout: not a positive integer: $TIMEOUT"
is_uint "$CPUS" && [ "$CPUS" -gt 0 ] || die "--cpus: not a positive integer: $CPUS"
is_uint "$MEM" && [ "$MEM" -ge 256 ] || die "--mem: need an integer >= 256: $MEM"

# Already inside a vcan-run.sh environment: nothing to set up.
if [ -n "${GYROD_VCAN_ACTIVE:-}" ] && ip link show dev vcan0 >/dev/null 2>&1; then
    exec "${CMD[@]}"
fi

now_ms() { local t; t=$(date +%s%N); echo $((t / 1000000)); }
fmt_ms() { printf '%d.%01ds' $(($1 / 1000)) $((($1 % 1000) / 100)); }
T_START=$(now_ms)

# Arguments for timeout(1): keep the terminal's job control sane when run
# interactively; otherwise let timeout kill CMD's whole process group.
timeout_args() {
    TIMEOUT_CMD=(timeout -k 10)
    if [ -t 0 ]; then TIMEOUT_CMD+=(--foreground); fi
    TIMEOUT_CMD+=("$TIMEOUT")
}

# ---------------------------------------------------------------- native mode
UNSHARE=(unshare -n)
[ "$(id -u)" -eq 0 ] || UNSHARE=(unshare -r -n)

native_possible() {
    command -v unshare >/dev/null 2>&1 && command -v ip >/dev/null 2>&1 || return 1
    "${UNSHARE[@]}" ip link add dev vcan0 type vcan >/dev/null 2>&1 && return 0
    modprobe vcan >/dev/null 2>&1 || return 1
    "${UNSHARE[@]}" ip link add dev vcan0 type vcan >/dev/null 2>&1
}

run_native() {
    local setup rc
    # shellcheck disable=SC2016
    setup='
        ip link set lo up multicast on || exit 125
        ip route add 224.0.0.0/4 dev lo || exit 125
        for i in $GYROD_VCAN_IFACES; do
            ip link add dev "$i" type vcan && ip link set "$i" up || exit 125
        done
        unset GYROD_VCAN_IFACES
        export GYROD_VCAN_ACTIVE=native
        exec "$@"'
    msg "native mode: network namespace with lo + $VCAN_IFACES (setup $(fmt_ms $(($(now_ms) - T_START))))"
    timeout_args
    rc=0
    GYROD_VCAN_IFACES=$VCAN_IFACES "${TIMEOUT_CMD[@]}" "${UNSHARE[@]}" -- \
        bash -c "$setup" "$PROG" "${CMD[@]}" || rc=$?
    if [ "$rc" -eq 124 ]; then msg "error: time limit of ${TIMEOUT}s hit"; fi
    exit "$rc"
}

if [ "$MODE" = native ] || { [ "$MODE" = auto ] && native_possible; }; then
    if [ "$MODE" = native ] && ! native_possible; then
        die "--native: cannot create a vcan interface in a new network namespace here"
    fi
    [ ${#RW_DIRS[@]} -eq 0 ] || vlog "--rw ignored in native mode (everything is writable)"
    run_native
fi

# ----------------------------------------------------------------- guest mode
SCRIPT_DIR=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")" && pwd -P)
GUEST_INIT=$SCRIPT_DIR/vcan-guest-init.sh
[ -r "$GUEST_INIT" ] || die "missing $GUEST_INIT"

CWD=$(pwd -P)
WORKDIR=$(git -C "$CWD" rev-parse --show-toplevel 2>/dev/null || true)
if [ -z "$WORKDIR" ]; then
    # No git (or a repository git refuses): look for a .git upwards.
    d=$CWD
    while [ "$d" != / ] && [ ! -e "$d/.git" ]; do d=$(dirname -- "$d"); done
    [ "$d" = / ] || WORKDIR=$d
fi
if [ -n "$WORKDIR" ] && [ -d "$WORKDIR" ]; then
    WORKDIR=$(cd -- "$WORKDIR" && pwd -P)
else
    WORKDIR=$CWD
fi
case "$CWD/" in "$WORKDIR"/*) ;; *) WORKDIR=$CWD ;; esac
[ "$WORKDIR" != / ] || die "refusing to share / read-write: run from a project directory"
RW_REAL=()
for d in ${RW_DIRS[@]+"${RW_DIRS[@]}"}; do
    [ -d "$d" ] || die "--rw: not a directory: $d"
    d=$(cd -- "$d" && pwd -P)
    [ "$d" != / ] || die "--rw: refusing to share /"
    RW_REAL+=("$d")
done

need_tools() {
    local missing=() pkgs=() t
    for t in qemu-system-x86_64:qemu-system-x86 cpio:cpio modprobe:kmod depmod:kmod \
             dpkg-deb:dpkg apt-get:apt timeout:coreutils flock:util-linux; do
        command -v "${t%%:*}" >/dev/null 2>&1 || { missing+=("${t%%:*}"); pkgs+=("${t#*:}"); }
    done
    if ! find_busybox >/dev/null; then missing+=(busybox-static); pkgs+=(busybox-static); fi
    [ ${#missing[@]} -gt 0 ] || return 0
    if [ "$(id -u)" -eq 0 ] && [ -z "${GYROD_VCAN_NO_INSTALL:-}" ] && command -v apt-get >/dev/null; then
        msg "installing missing host tools: ${pkgs[*]}"
        if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
                "${pkgs[@]}" </dev/null >&2; then
            apt-get update -qq </dev/null >&2 || true
            DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
                "${pkgs[@]}" </dev/null >&2 || die "cannot install ${pkgs[*]}"
        fi
        find_busybox >/dev/null || die "no static busybox even after installing busybox-static"
    else
        die "missing host tools: ${missing[*]} (apt-get install ${pkgs[*]})"
    fi
}

find_busybox() {
    local b
    for b in ${GYROD_VCAN_BUSYBOX:-} /bin/busybox /usr/bin/busybox /usr/lib/initramfs-tools/bin/busybox; do
        [ -n "$b" ] && [ -x "$b" ] || continue
        case "$(LC_ALL=C ldd "$b" 2>&1 || true)" in *"not a dynamic executable"*)
            echo "$b"; return 0 ;;
        esac
    done
    return 1
}

need_tools
BUSYBOX=$(find_busybox)

# Cache directory, outside the repository.
pick_cache() {
    local c
    for c in ${GYROD_VCAN_CACHE:-/var/cache/gyrod-vcan} "${XDG_CACHE_HOME:-${HOME:-/tmp}/.cache}/gyrod-vcan"; do
        if mkdir -p -- "$c" 2>/dev/null && [ -w "$c" ]; then
            (cd -- "$c" && pwd -P); return 0
        fi
        [ -z "${GYROD_VCAN_CACHE:-}" ] || die "GYROD_VCAN_CACHE=$GYROD_VCAN_CACHE is not writable"
    done
    return 1
}
CACHE=$(pick_cache) || die "no writable cache directory"
case "$CACHE/" in "$WORKDIR"/*) msg "warning: cache $CACHE is inside the working tree $WORKDIR" ;; esac

TMP=""
QEMU_PID="" TAIL_PIDS=()
cleanup() {
    local p
    [ -z "$QEMU_PID" ] || kill "$QEMU_PID" 2>/dev/null || true
    for p in ${TAIL_PIDS[@]+"${TAIL_PIDS[@]}"}; do kill "$p" 2>/dev/null || true; done
    [ -z "$TMP" ] || rm -rf -- "$TMP"
}
trap cleanup EXIT
trap 'msg "interrupted"; exit 130' INT
trap 'msg "terminated"; exit 143' TERM HUP

TMP=$(mktemp -d "${TMPDIR:-/tmp}/gyrod-vcan.XXXXXX")

# Serialise cache updates between concurrent runs.
exec 9>"$CACHE/.lock"
flock 9

# Newest linux-image-6.1.0-N-amd64[-unsigned] known to apt (non-rt, non-cloud).
choose_kernel_pkg() {
    local list
    list=$(apt-cache search --names-only '^linux-image-6\.1\.0-[0-9]+-amd64(-unsigned)?$' 2>/dev/null | awk '{print $1}' || true)
    if [ -z "$list" ] && [ "$(id -u)" -eq 0 ]; then
        msg "apt-cache knows no linux-image-6.1.0-*-amd64; running apt-get update"
        apt-get update -qq </dev/null >&2 || true
        list=$(apt-cache search --names-only '^linux-image-6\.1\.0-[0-9]+-amd64(-unsigned)?$' 2>/dev/null | awk '{print $1}' || true)
    fi
    [ -n "$list" ] || return 1
    # Sort by ABI number, unsigned before signed at the same ABI; take the newest.
    printf '%s\n' "$list" | awk '{ n = $0; sub(/^linux-image-6\.1\.0-/, "", n); sub(/-.*/, "", n);
                                   print n, ($0 ~ /-unsigned$/ ? 1 : 0), $0 }' |
        sort -k1,1n -k2,2n | tail -n 1 | awk '{print $3}'
}

MODULES="vcan can-raw can-bcm 9p 9pnet_virtio virtio_pci"

# Uncompressed ELF kernel from a bzImage, using the boot protocol's setup
# header (payload_offset at 0x248, payload_length at 0x24c, both relative to
# the protected-mode code that follows the (setup_sects + 1) * 512 byte setup).
extract_vmlinux() {
    local bz=$1 out=$2 sects poff plen start magic
    sects=$(od -An -v -t u1 -j $((0x1f1)) -N 1 "$bz" | tr -d ' ')
    [ "$sects" != 0 ] || sects=4
    poff=$(od -An -v -t u4 -j $((0x248)) -N 4 "$bz" | tr -d ' ')
    plen=$(od -An -v -t u4 -j $((0x24c)) -N 4 "$bz" | tr -d ' ')
    is_uint "$sects" && is_uint "$poff" && is_uint "$plen" && [ "$plen" -gt 0 ] || return 1
    start=$(((sects + 1) * 512 + poff))
    magic=$(od -An -v -t x1 -j "$start" -N 4 "$bz" | tr -d ' ')
    case "$magic" in
        fd377a58) tail -c +$((start + 1)) "$bz" | head -c "$plen" | xz -dc --single-stream >"$out" 2>/dev/null || true ;;
        28b52ffd) tail -c +$((start + 1)) "$bz" | head -c "$plen" | zstd -qdc >"$out" 2>/dev/null || true ;;
        1f8b*) tail -c +$((start + 1)) "$bz" | head -c "$plen" | gzip -dc >"$out" 2>/dev/null || true ;;
        *) return 1 ;;
    esac
    [ "$(od -An -v -t x1 -N 4 "$out" 2>/dev/null | tr -d ' ')" = 7f454c46 ] && [ "$(stat -c %s "$out")" -gt 1000000 ]
}

# Download and unpack $1 into $CACHE/kernels/<pkg>; print that directory.
prepare_kernel() {
    local pkg=$1 localdeb=${2:-} kdir=$CACHE/kernels/$1 work deb kver src f
    if [ -s "$kdir/vmlinuz" ] && [ -s "$kdir/modules/order" ] && [ -s "$kdir/kver" ] &&
        [ "$(cat "$kdir/builder" 2>/dev/null)" = "$BUILDER_VERSION" ]; then
        echo "$kdir"; return 0
    fi
    work=$(mktemp -d "$CACHE/dl.XXXXXX")
    chmod 755 "$work"
    if [ -n "$localdeb" ]; then
        msg "unpacking kernel package $localdeb into $CACHE (first run only)"
        cp -- "$localdeb" "$work/kernel.deb" || { rm -rf -- "$work"; die "cannot read $localdeb"; }
    else
        msg "fetching kernel package $pkg into $CACHE (first run only)"
        local aptopt=()
        [ "$(id -u)" -ne 0 ] || aptopt=(-o APT::Sandbox::User=root)
        (cd -- "$work" && apt-get download -qq ${aptopt[@]+"${aptopt[@]}"} "$pkg" </dev/null >&2) ||
            { rm -rf -- "$work"; die "apt-get download $pkg failed"; }
    fi
    deb=$(ls "$work"/*.deb 2>/dev/null | head -n 1)
    [ -n "$deb" ] || { rm -rf -- "$work"; die "apt-get download $pkg gave no .deb"; }
    mkdir -p "$work/x" "$work/out/modules"
    dpkg-deb -x "$deb" "$work/x" || { rm -rf -- "$work"; die "dpkg-deb -x $deb failed"; }
    kver=$(ls "$work/x/lib/modules" 2>/dev/null | head -n 1)
    [ -n "$kver" ] && [ -f "$work/x/boot/vmlinuz-$kver" ] ||
        { rm -rf -- "$work"; die "$pkg: no vmlinuz/modules found"; }
    depmod -b "$work/x" "$kver" || { rm -rf -- "$work"; die "depmod -b failed"; }
    # Dependency-ordered insmod list of the modules (and their deps) we need.
    # shellcheck disable=SC2086
    modprobe -d "$work/x" -S "$kver" --show-depends -a $MODULES >"$work/deps" 2>"$work/deps.err" ||
        { cat "$work/deps.err" >&2; rm -rf -- "$work"; die "$pkg lacks some of: $MODULES"; }
    : >"$work/out/modules/order"
    awk '$1 == "insmod" && !seen[$2]++ { print $2 }' "$work/deps" | while read -r src; do
        f=$(basename "$src")
        case "$f" in
            *.ko) cp "$src" "$work/out/modules/$f" ;;
            *.ko.xz) f=${f%.xz}; xz -dc "$src" >"$work/out/modules/$f" ;;
            *.ko.zst) f=${f%.zst}; zstd -qdc "$src" >"$work/out/modules/$f" ;;
            *.ko.gz) f=${f%.gz}; gzip -dc "$src" >"$work/out/modules/$f" ;;
            *) echo "unknown module format: $src" >&2; exit 1 ;;
        esac
        echo "$f" >>"$work/out/modules/order"
    done || { rm -rf -- "$work"; die "cannot unpack the modules"; }
    cp "$work/x/boot/vmlinuz-$kver" "$work/out/vmlinuz"
    # Under TCG, decompressing the bzImage in the guest costs seconds: keep
    # the uncompressed ELF too, which QEMU boots directly (PVH entry point).
    if grep -q '^CONFIG_PVH=y' "$work/x/boot/config-$kver" 2>/dev/null &&
        extract_vmlinux "$work/out/vmlinuz" "$work/out/vmlinux"; then
        vlog "extracted the uncompressed kernel for a PVH boot"
    else
        rm -f "$work/out/vmlinux"
    fi
    echo "$kver" >"$work/out/kver"
    echo "$pkg" >"$work/out/pkg"
    echo "$BUILDER_VERSION" >"$work/out/builder"
    vlog "modules: $(tr '\n' ' ' <"$work/out/modules/order")"
    rm -rf -- "$kdir"
    mkdir -p "$CACHE/kernels"
    mv "$work/out" "$kdir"
    rm -rf -- "$work"
    echo "$kdir"
}

KPKG=${GYROD_VCAN_KERNEL:-}
KDEB=${GYROD_VCAN_KERNEL_DEB:-}
if [ -n "$KDEB" ]; then
    [ -f "$KDEB" ] || die "GYROD_VCAN_KERNEL_DEB: no such file: $KDEB"
    KPKG=local-$(sha256sum <"$KDEB" | cut -c1-16)
fi
if [ -z "$KPKG" ] && [ -z "${GYROD_VCAN_REFRESH:-}" ] && [ -s "$CACHE/current" ]; then
    KPKG=$(cat "$CACHE/current")
    [ -s "$CACHE/kernels/$KPKG/vmlinuz" ] || KPKG=""
fi
if [ -z "$KPKG" ]; then
    KPKG=$(choose_kernel_pkg) || die "no linux-image-6.1.0-*-amd64 package known to apt (apt-get update?)"
fi
case "$KPKG" in */*|.*|'') die "bad kernel package name: $KPKG" ;; esac
[ -z "${GYROD_VCAN_REFRESH:-}" ] || rm -rf -- "${CACHE:?}/kernels/$KPKG"
KDIR=$(prepare_kernel "$KPKG" "$KDEB")
[ -n "${GYROD_VCAN_KERNEL:-}$KDEB" ] || echo "$KPKG" >"$CACHE/current"
KVER=$(cat "$KDIR/kver")

# initramfs: rebuilt when the init script, the module set, busybox or this
# builder change.
IHASH=$( { echo "$BUILDER_VERSION"; cat "$GUEST_INIT" "$KDIR/modules/order"; sha256sum "$BUSYBOX"; } |
         sha256sum | cut -c1-16)
INITRD=$KDIR/initramfs-$IHASH.cpio.gz
if [ ! -s "$INITRD" ]; then
    vlog "building $INITRD"
    st=$TMP/initramfs
    mkdir -p "$st/bin" "$st/sbin" "$st/dev" "$st/proc" "$st/sys" "$st/newroot" "$st/ctl" "$st/tmp" "$st/modules"
    cp "$BUSYBOX" "$st/bin/busybox"
    cp "$GUEST_INIT" "$st/init"
    chmod 755 "$st/init" "$st/bin/busybox"
    cp "$KDIR/modules/"*.ko "$KDIR/modules/order" "$st/modules/"
    mknod -m 600 "$st/dev/console" c 5 1 2>/dev/null || true
    (cd "$st" && find . -mindepth 1 | LC_ALL=C sort | cpio -o -H newc -R 0:0 --quiet | gzip -1) \
        >"$INITRD.tmp" || die "cannot build the initramfs"
    rm -f "$KDIR"/initramfs-*.cpio.gz
    mv "$INITRD.tmp" "$INITRD"
    rm -rf -- "$st"
fi
flock -u 9
exec 9>&-

# ------------------------------------------------------------ the guest run
CTL=$TMP/ctl
mkdir -p "$CTL"

sq() { printf "'%s'" "$(printf '%s' "$1" | sed "s/'/'\\\\''/g")"; }
{
    echo "GUEST_WORKDIR=$(sq "$WORKDIR")"
    echo "GUEST_CTL=/run/gyrod-vcan"
    echo "HOST_EPOCH=$(date +%s)"
    echo "VCAN_IFACES=$(sq "$VCAN_IFACES")"
    printf 'set --'
    for d in ${RW_REAL[@]+"${RW_REAL[@]}"}; do printf ' %s' "$(sq "$d")"; done
    echo
} >"$CTL/config"

{
    echo '# generated by vcan-run.sh'
    printf 'export PATH=%q\n' /usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
    echo 'export HOME=/tmp USER=root LOGNAME=root SHELL=/bin/bash GYROD_VCAN_ACTIVE=guest'
    printf 'export TERM=%q\n' "${TERM:-dumb}"
    printf 'export LANG=%q\n' "${LANG:-C.UTF-8}"
    for v in $(compgen -e); do
        case "$v" in
            GYR_*|GYROD_*|CI|TZ|LC_ALL) [ "$v" = GYROD_VCAN_ACTIVE ] || printf 'export %s=%q\n' "$v" "${!v}" ;;
        esac
    done
    printf 'cd -- %q || exit 125\n' "$CWD"
    printf 'exec'
    printf ' %q' "${CMD[@]}"
    echo
} >"$CTL/cmd.sh"

KERNEL_IMG=$KDIR/vmlinuz
[ ! -s "$KDIR/vmlinux" ] || KERNEL_IMG=$KDIR/vmlinux
qpath() { printf '%s' "${1//,/,,}"; }
# shellcheck disable=SC2054 # the commas are QEMU option syntax
QEMU=(qemu-system-x86_64 -nodefaults -no-user-config -machine "${GYROD_VCAN_MACHINE:-q35}"
      -accel tcg,thread=multi -cpu "${GYROD_VCAN_CPU:-max}" -smp "$CPUS" -m "$MEM"
      -display none -nic none -no-reboot -rtc base=utc
      -serial "file:$TMP/console.log" -monitor "unix:$TMP/monitor.sock,server=on,wait=off"
      -kernel "$KERNEL_IMG" -initrd "$INITRD"
      -virtfs "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap"
      -virtfs "local,path=$(qpath "$WORKDIR"),mount_tag=gyrodwork,security_model=none,multidevs=remap"
      -virtfs "local,path=$(qpath "$CTL"),mount_tag=gyrodctl,security_model=none,multidevs=remap")
n=0
for d in ${RW_REAL[@]+"${RW_REAL[@]}"}; do
    n=$((n + 1))
    QEMU+=(-virtfs "local,path=$(qpath "$d"),mount_tag=gyrodrw$n,security_model=none,multidevs=remap")
done
APPEND="console=ttyS0 panic=-1 oops=panic mitigations=off tsc=reliable clocksource=tsc"
APPEND+=" 8250.nr_uarts=1 random.trust_cpu=on nowatchdog ${GYROD_VCAN_APPEND:-}"
[ "$VERBOSE" = 1 ] || APPEND+=" quiet loglevel=3"
QEMU+=(-append "$APPEND")

# A guest that has not started CMD after BOOT_TIMEOUT seconds is taken as hung
# (seen rarely with TCG) and booted once more.  CMD never runs twice.
BOOT_TIMEOUT=${GYROD_VCAN_BOOT_TIMEOUT:-120}
is_uint "$BOOT_TIMEOUT" && [ "$BOOT_TIMEOUT" -gt 0 ] || die "GYROD_VCAN_BOOT_TIMEOUT: not a positive integer"
ATTEMPTS=2

show_boot_log() {
    msg "---- guest console ----"
    cat "$TMP/console.log" >&2 2>/dev/null || true
    if [ -s "$TMP/qemu.log" ]; then
        msg "---- qemu ----"
        cat "$TMP/qemu.log" >&2
    fi
    cat "$TMP/monitor.log" >&2 2>/dev/null || true
    msg "----"
}

# Best effort: where the vCPUs are, from the QEMU monitor (for hangs).
monitor_cpus() {
    command -v python3 >/dev/null 2>&1 || return 0
    timeout 5 python3 - "$TMP/monitor.sock" <<'PY' >"$TMP/monitor.log" 2>&1 || true
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.settimeout(2)
s.connect(sys.argv[1])
s.sendall(b"info registers -a\n")
time.sleep(1)
data = b""
try:
    while True:
        chunk = s.recv(65536)
        if not chunk:
            break
        data += chunk
except socket.timeout:
    pass
rips = [l.split()[0] for l in data.decode(errors="replace").splitlines() if l.startswith("RIP=")]
print("qemu monitor: vCPU instruction pointers:", " ".join(rips) or "(none)")
PY
}

attempt=0
while :; do
    attempt=$((attempt + 1))
    left=$((TIMEOUT - ($(now_ms) - T_START) / 1000))
    if [ "$left" -le 0 ]; then
        msg "error: time limit of ${TIMEOUT}s hit while booting the guest"
        exit 124
    fi
    rm -f "$CTL/started" "$CTL/rc" "$CTL/init-error" "$TMP/boot-hung" "$TMP/monitor.sock" "$TMP/monitor.log"
    : >"$CTL/stdout"; : >"$CTL/stderr"; : >"$TMP/console.log"; : >"$TMP/qemu.log"
    T_BOOT=$(now_ms)

    TIMEOUT_CMD=(timeout -k 10)
    if [ -t 0 ]; then TIMEOUT_CMD+=(--foreground); fi
    "${TIMEOUT_CMD[@]}" "$left" "${QEMU[@]}" </dev/null >"$TMP/qemu.log" 2>&1 &
    QEMU_PID=$!

    TAIL_PIDS=()
    if [ "$VERBOSE" = 1 ]; then
        tail -s 0.1 -n +1 -f --pid="$QEMU_PID" "$TMP/console.log" >&2 2>/dev/null &
        TAIL_PIDS+=($!)
    fi
    tail -s 0.1 -n +1 -f --pid="$QEMU_PID" "$CTL/stdout" &
    TAIL_PIDS+=($!)
    (
        # Wait for the guest to start CMD; report the boot before CMD's
        # first stderr line, then stream its stderr.
        deadline=$((T_BOOT + BOOT_TIMEOUT * 1000))
        while [ ! -e "$CTL/started" ] && kill -0 "$QEMU_PID" 2>/dev/null; do
            if [ "$(now_ms)" -gt "$deadline" ]; then
                : >"$TMP/boot-hung"
                monitor_cpus
                kill "$QEMU_PID" 2>/dev/null
                exit 0
            fi
            sleep 0.05
        done
        if [ -e "$CTL/started" ]; then
            boot=$(fmt_ms $(($(now_ms) - T_BOOT)))
            total=$(fmt_ms $(($(now_ms) - T_START)))
            msg "guest mode (QEMU/TCG, kernel $KVER, $CPUS cpus, $MEM MiB): booted in $boot, $total after start"
        fi
        exec tail -s 0.1 -n +1 -f --pid="$QEMU_PID" "$CTL/stderr" >&2
    ) &
    TAIL_PIDS+=($!)

    qrc=0
    wait "$QEMU_PID" || qrc=$?
    QEMU_PID=""
    for p in "${TAIL_PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
    TAIL_PIDS=()

    if [ -s "$CTL/rc" ]; then
        rc=$(cat "$CTL/rc")
        is_uint "$rc" || die "bad exit status from the guest: $rc"
        vlog "guest run took $(fmt_ms $(($(now_ms) - T_START))), CMD exit status $rc"
        exit "$rc"
    fi
    if [ -e "$TMP/boot-hung" ] && [ ! -e "$CTL/started" ]; then
        if [ "$attempt" -lt "$ATTEMPTS" ]; then
            [ "$VERBOSE" = 1 ] || show_boot_log
            msg "warning: the guest did not come up within ${BOOT_TIMEOUT}s; booting it again"
            continue
        fi
        show_boot_log
        msg "error: the guest did not come up within ${BOOT_TIMEOUT}s (tried $attempt times)"
        exit 125
    fi
    break
done

if [ "$qrc" -eq 124 ]; then
    [ -e "$CTL/started" ] || show_boot_log
    msg "error: time limit of ${TIMEOUT}s hit$([ -e "$CTL/started" ] || echo ' while booting the guest')"
    exit 124
fi
show_boot_log
if [ -s "$CTL/init-error" ]; then
    msg "error: guest init failed: $(cat "$CTL/init-error")"
elif [ -e "$CTL/started" ]; then
    msg "error: the guest died while running the command (qemu exit $qrc)"
else
    msg "error: the guest did not boot (qemu exit $qrc)"
fi
exit 125
