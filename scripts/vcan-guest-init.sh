#!/bin/busybox sh
# /init of the throwaway QEMU guest started by scripts/vcan-run.sh (guest mode).
#
# Runs as PID 1 from a busybox-static initramfs.  It loads the CAN and 9p
# modules, mounts the host's root file system read-only over virtio-9p, the
# host's working tree read-write on top of it at the same path, and a small
# control directory (tag gyrodctl) that carries the command to run (cmd.sh)
# and receives its output (stdout, stderr) and exit status (rc).  It then
# sets up lo (multicast + 224.0.0.0/4 route) and vcan0/vcan1, chroots into
# the host root, runs the command and ends the guest (reboot -f, which
# QEMU's -no-reboot turns into an exit).
#
# Nothing here is meant to be run on the host.  Progress and errors go to the
# serial console (ttyS0), which vcan-run.sh keeps in a log and shows only on
# failure or with --verbose.

/bin/busybox mkdir -p /bin /sbin /proc /sys /dev /newroot /ctl
/bin/busybox --install -s /bin
export PATH=/bin:/sbin

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev 2>/dev/null
# The initramfs may have been built without /dev/console (non-root build).
exec </dev/console >/dev/console 2>&1

say() { echo "gyrod-vcan-init: $*"; }
# QEMU runs with -no-reboot, so a reboot ends it (this works with acpi=off,
# where a power-off would only halt the CPUs).
halt_guest() {
    reboot -f
    echo b >/proc/sysrq-trigger
    sleep 30
}
step() { say "[$(cut -d' ' -f1 /proc/uptime)] $*"; }
die() {
    say "FATAL: $*"
    [ -d /ctl/. ] && echo "$*" >/ctl/init-error 2>/dev/null
    sync
    halt_guest
}

R=/newroot
# 9p: msize is clamped by the kernel to what virtio can carry.
P9="trans=virtio,version=9p2000.L,msize=512000"

step "loading modules"
while read -r m; do
    [ -n "$m" ] || continue
    insmod "/modules/$m" || die "insmod $m failed"
done </modules/order

step "mounting the shares"
mount -t 9p -o "$P9,cache=none" gyrodctl /ctl || die "cannot mount the control share"
[ -r /ctl/config ] || die "no /ctl/config"
# Defines GUEST_WORKDIR, GUEST_CTL, HOST_EPOCH, VCAN_IFACES.
. /ctl/config

# Time: the RTC (qemu -rtc base=utc) normally sets the clock at boot; fall
# back to the host's time passed in config when it is clearly off.
now=$(date +%s)
if [ -n "${HOST_EPOCH:-}" ] && { [ "$now" -lt "$((HOST_EPOCH - 60))" ] || [ "$now" -gt "$((HOST_EPOCH + 3600))" ]; }; then
    date -u -s "@$HOST_EPOCH" >/dev/null 2>&1 || say "cannot set the date"
fi

mount -t 9p -o "$P9,ro,cache=loose" hostroot "$R" || die "cannot mount the host root"
mount -t proc proc "$R/proc" || die "mount proc"
mount -t sysfs sysfs "$R/sys" || die "mount sys"
mount -t devtmpfs devtmpfs "$R/dev" || die "mount dev"
mkdir -p "$R/dev/pts" "$R/dev/shm" "$R/dev/mqueue"
mount -t devpts -o newinstance,ptmxmode=0666,mode=0620,gid=5 devpts "$R/dev/pts" || die "mount devpts"
rm -f "$R/dev/ptmx" && ln -s pts/ptmx "$R/dev/ptmx"
mount -t tmpfs -o mode=1777 tmpfs "$R/dev/shm" || die "mount /dev/shm"
mount -t mqueue mqueue "$R/dev/mqueue" 2>/dev/null
mount -t cgroup2 cgroup2 "$R/sys/fs/cgroup" 2>/dev/null
for d in /tmp /var/tmp; do
    mount -t tmpfs -o mode=1777 tmpfs "$R$d" || die "mount $d"
done
mount -t tmpfs -o mode=0755 tmpfs "$R/run" || die "mount /run"
mkdir -p "$R/run/lock" "$R/run/user" && chmod 1777 "$R/run/lock"
# Other places a read-only root may need to be writable, where they exist.
for d in /var/log /var/cache /root; do
    [ -d "$R$d" ] && mount -t tmpfs tmpfs "$R$d"
done

mkdir -p "$R$GUEST_CTL" || die "mkdir $GUEST_CTL"
mount --bind /ctl "$R$GUEST_CTL" || die "bind the control share"
# The working tree may live under a directory covered by a tmpfs above
# (e.g. a clone in /tmp): create its mount point there if needed.
mkdir -p "$R$GUEST_WORKDIR" 2>/dev/null
mount -t 9p -o "$P9,cache=mmap" gyrodwork "$R$GUEST_WORKDIR" || die "cannot mount the working tree $GUEST_WORKDIR"
# Extra read-write shares (vcan-run.sh --rw DIR), listed by config's "set --".
n=0
for d in "$@"; do
    n=$((n + 1))
    mkdir -p "$R$d" 2>/dev/null
    mount -t 9p -o "$P9,cache=mmap" "gyrodrw$n" "$R$d" || die "cannot mount $d"
done

step "network set-up"
# Networking: only lo and the vcan interfaces exist (qemu -nic none).
c() { chroot "$R" "$@"; }
IP=/usr/sbin/ip
[ -x "$R$IP" ] || IP=/sbin/ip
[ -x "$R$IP" ] || IP=/bin/ip
[ -x "$R$IP" ] || die "no iproute2 ip in the host root"
{
    echo "link set lo up multicast on"
    echo "route add 224.0.0.0/4 dev lo"
    for i in ${VCAN_IFACES:-vcan0}; do
        echo "link add dev $i type vcan"
        echo "link set $i up"
    done
} >/tmp/ip.batch
# One ip run (each one loads its libraries over 9p, which is slow under TCG).
c "$IP" -batch - </tmp/ip.batch || die "network set-up failed: $(tr '\n' ';' </tmp/ip.batch)"
hostname gyrod-vcan 2>/dev/null

step "running the command"
: >/ctl/started
c /usr/bin/env -i /bin/bash --noprofile --norc "$GUEST_CTL/cmd.sh" \
    </dev/null >>"$R$GUEST_CTL/stdout" 2>>"$R$GUEST_CTL/stderr"
rc=$?
step "command exited with status $rc"
echo "$rc" >/ctl/rc.tmp && mv /ctl/rc.tmp /ctl/rc
sync
step "powering off"
halt_guest
