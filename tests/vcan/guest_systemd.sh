#!/usr/bin/env bash
# The installed gyrod under a real systemd (docs/daemon.md, "The systemd
# test"): `make install` (mk/install.mk, PREFIX=/usr/local, on a tmpfs) puts
# the binaries, the example config and systemd/gyrod.service in place, then
# the host's own /lib/systemd/systemd runs as PID 1 of a new PID, mount and
# cgroup namespace (a container, container=gyrod-test) with
#   - the unit path limited to a few stub targets of this test (instead of
#     the host's whole boot), the journal and exit units linked from
#     /lib/systemd/system, and /usr/local/lib/systemd/system where make
#     install put gyrod.service, unchanged;
#   - systemd-journald running, so gyrod's stderr lands in the journal.
# Driven with systemctl (through nsenter, in systemd's namespaces):
#   - start: Type=notify reaches active/running (READY=1), StatusText set,
#     ExecStartPre (--check-config) ran, a DynamicUser UID, the sandbox
#     (ProtectSystem=strict: /usr/local read-only; PrivateTmp) in effect;
#   - reload with a changed config (channel.0 T): applied (STATUS text and
#     journal), same MainPID; reload with T = -1: refused with FILE:LINE,
#     the service stays active on its old design;
#   - the watchdog (WatchdogSec=2s) is kicked and never trips: several
#     intervals later NRestarts=0, same MainPID;
#   - stop: inactive, Result=success, gyrod exited with status 0, in well
#     under TimeoutStopSec;
#   - a start with an invalid config fails in ExecStartPre;
#   - [rt] priority and mlock work for the DynamicUser under the unit's
#     LimitRTPRIO / LimitMEMLOCK (a third start, at 250 Hz);
#   - gyrod's own log in StateDirectory=gyrod, GYROD_CONFIG first;
#   - a CAN interface that appears late: the unit keeps retrying (no start
#     limit) and runs once it is there;
#   - journal priorities: `journalctl -p warning` has the refused reload,
#     not the applied one (a notice);
#   - `systemctl exit N` ends the manager with status N (N = 0 when every
#     check passed).
# Needs real root (not a user namespace) and cgroup2: the vcan-run.sh guest.
# shellcheck disable=SC2317 # the functions called through check and wait_for
set -euo pipefail
. "$(dirname "$0")/ini-edit.sh"
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_systemd}"
SYSTEMD=/lib/systemd/systemd
PREFIX=/usr/local
UNIT_DIR=$PREFIX/lib/systemd/system
CONF=$PREFIX/etc/gyrod/gyrod.ini

now_ms() { local t; t=$(date +%s%N); echo $((t / 1000000)); }

# ------------------------------------------------------------ outer stage
# Everything happens in a private mount namespace, so the tmpfs mounts over
# /usr/local and /run disappear with this test (the guest runs other tests
# after it).
if [ "${GYR_SYSTEMD_TEST_INNER:-}" != 1 ]; then
    why=""
    if [ "$(id -u)" -ne 0 ] || [ "$(awk '{print $1 $2 $3}' /proc/self/uid_map)" != 004294967295 ]; then
        why="not real root (a user namespace or an unprivileged user)"
    elif [ ! -x "$SYSTEMD" ]; then
        why="no $SYSTEMD"
    elif [ "$(stat -fc %T /sys/fs/cgroup 2>/dev/null)" != cgroup2fs ]; then
        why="no cgroup2 on /sys/fs/cgroup"
    fi
    if [ -n "$why" ]; then
        if [ "${GYROD_VCAN_ACTIVE:-}" = guest ]; then
            echo "FAIL: systemd test cannot run in the vcan guest: $why" >&2
            exit 1
        fi
        echo "result: systemd: skipped: $why (it runs in the vcan-run.sh guest)"
        exit 0
    fi
    mkdir -p "$OUT"
    GYR_SYSTEMD_TEST_INNER=1 exec unshare --mount --propagation private -- "$BASH" "$0" "$@"
fi

# ------------------------------------------------------------ inner stage
T0=$(now_ms)
OUT=$(cd "$OUT" && pwd -P)
rm -f "$OUT"/*.log "$OUT"/*.txt

# A /run of our own: systemd's sockets and the journal never outlive the test.
mount -t tmpfs -o mode=0755 tmpfs /run
mkdir -p /run/lock && chmod 1777 /run/lock
mount -t tmpfs -o mode=0755 tmpfs "$PREFIX"
# StateDirectory=gyrod (gyrod's own log) needs a writable /var/lib: the
# guest's root is the host's, read-only
mount -t tmpfs -o mode=0755 tmpfs /var/lib

# The real install (mk/install.mk alone: it only needs the binaries in
# $BUILD, so nothing is rebuilt here).
make -s -f mk/install.mk BUILD="$BUILD" PREFIX="$PREFIX" install >"$OUT/install.log" 2>&1 ||
    { cat "$OUT/install.log"; echo "FAIL: make install" >&2; exit 1; }
for f in bin/gyrod bin/gyrosim bin/gyroctl etc/gyrod/gyrod.ini lib/systemd/system/gyrod.service; do
    [ -e "$PREFIX/$f" ] || { echo "FAIL: make install did not install $PREFIX/$f" >&2; exit 1; }
done

# The unit set.  Stubs of the boot targets gyrod.service's default
# dependencies name (Requires=sysinit.target, After=basic.target ...): this
# test boots no host services.  The journal and the exit path are the host's.
U=/run/gyrod-test/units
mkdir -p "$U" /run/gyrod-test/no-generators
stub() {
    local name=$1; shift
    { echo "# stub of the gyrod systemd test (tests/vcan/guest_systemd.sh)"
      echo "[Unit]"; echo "Description=$name (gyrod test stub)"; echo "DefaultDependencies=no"
      printf '%s\n' "$@"; } >"$U/$name"
}
stub sysinit.target Wants=systemd-journald.service After=systemd-journald.service
stub basic.target Requires=sysinit.target After=sysinit.target
stub network.target
stub multi-user.target Requires=basic.target After=basic.target
# gyrod-test.target refers to gyrod.service (an ordering only, it does not
# start it) so that systemd keeps the unit loaded once it is inactive: an
# inactive unit nothing refers to is garbage-collected at once, and
# `systemctl show` would then report a freshly loaded unit's defaults
# (ExecMainPID=0, ExecMainCode=0) instead of how gyrod ended.
stub gyrod-test.target Requires=multi-user.target After=multi-user.target AllowIsolate=yes \
    Before=gyrod.service
for f in systemd-journald.service systemd-journald.socket exit.target systemd-exit.service \
         shutdown.target umount.target final.target; do
    ln -s "/lib/systemd/system/$f" "$U/$f"
done

T_INST=$(now_ms)

# A cgroup of its own (below this shell's: the guest's root cgroup, or a
# delegated place elsewhere), which systemd sees as the root: the new PID
# namespace's first process moves into it, then unshares the cgroup
# namespace and mounts cgroup2 again (after an unmount: the kernel refuses
# the same superblock stacked on the same mount point, EBUSY).  The manager
# logs to the journal once journald runs (to the guest's kmsg before that);
# the whole journal is kept in $OUT/journal.txt.
CG=/sys/fs/cgroup$(awk -F: '$1 == "0" { print $3 }' /proc/self/cgroup)
CG=${CG%/}/gyrod-systemd-test.$$
mkdir "$CG"

UPID="" SDPID=""
cleanup() {
    if [ -n "$SDPID" ] && kill -0 "$SDPID" 2>/dev/null; then
        kill -KILL "$SDPID" 2>/dev/null || true     # PID 1 of its namespace: all of it goes
    fi
    [ -z "$UPID" ] || wait "$UPID" 2>/dev/null || true
    find "$CG" -depth -type d -exec rmdir {} + 2>/dev/null || true
}
trap cleanup EXIT

# shellcheck disable=SC2016
unshare --pid --fork --mount --mount-proc --uts --ipc --propagation private -- \
    /bin/sh -c 'echo $$ >"$1/cgroup.procs" && shift && exec "$@"' sh "$CG" \
    unshare --cgroup -- \
    /bin/sh -c 'umount /sys/fs/cgroup && mount -t cgroup2 cgroup2 /sys/fs/cgroup && exec "$@"' sh \
    env -i container=gyrod-test LANG=C.UTF-8 \
        PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
        SYSTEMD_UNIT_PATH="$U:$UNIT_DIR" \
        SYSTEMD_GENERATOR_PATH=/run/gyrod-test/no-generators \
        SYSTEMD_ENVIRONMENT_GENERATOR_PATH=/run/gyrod-test/no-generators \
    "$SYSTEMD" --system --unit=gyrod-test.target --show-status=no \
        --log-target=journal-or-kmsg --log-level=info \
    </dev/null >"$OUT/systemd.log" 2>&1 &
UPID=$!

fatal() {
    echo "FAIL: $*" >&2
    echo "---- systemd.log" >&2; tail -n 40 "$OUT/systemd.log" >&2 || true
    echo "---- kmsg" >&2; dmesg 2>/dev/null | tail -n 30 >&2 || true
    if [ -n "$SDPID" ]; then
        echo "---- journal" >&2
        timeout 20 nsenter -t "$SDPID" -m -p -r -w -- journalctl -b --no-pager -n 60 >&2 || true
    fi
    exit 1
}
# wait_for SECONDS WHAT CMD...: poll CMD every 0.2 s.
wait_for() {
    local s=$1 what=$2 end; shift 2
    end=$(($(now_ms) + s * 1000))
    until "$@"; do
        [ "$(now_ms)" -lt "$end" ] || { echo "timed out after ${s}s waiting for: $what" >&2; return 1; }
        sleep 0.2
    done
}

child_of() { awk '{print $1}' "/proc/$1/task/$1/children" 2>/dev/null; }
forked() { [ -n "$(child_of "$UPID")" ] || ! kill -0 "$UPID" 2>/dev/null; }
wait_for 10 "systemd forked" forked || true
[ -n "$(child_of "$UPID")" ] || fatal "unshare started no systemd"
SDPID=$(child_of "$UPID")
# Run in systemd's PID and mount namespaces (its /proc, where systemctl
# sees PID 1 as the manager).
ins() { timeout 30 nsenter -t "$SDPID" -m -p -r -w -- "$@"; }
sctl() { ins systemctl --no-pager "$@"; }
journal() { ins journalctl --no-pager -o cat "$@"; }

state=""
manager_up() {
    state=$(ins systemctl is-system-running 2>/dev/null) || true
    case "$state" in offline|starting|initializing|"") return 1 ;; esac
}
wait_for 60 "the manager" manager_up || true
[ "$state" = running ] || fatal "systemd did not reach gyrod-test.target (state '$state')"
T_BOOT=$(now_ms)
[ "$(sctl is-active systemd-journald.service)" = active ] || fatal "systemd-journald is not running"

CHECKS=()
check() { # check NAME CONDITION...
    local name=$1; shift
    if "$@"; then CHECKS+=("ok:   $name"); else CHECKS+=("FAIL: $name"); fi
}

# us_to_ms FROM TO: milliseconds between two systemd monotonic timestamps (us).
us_to_ms() { echo $(((${2:-0} - ${1:-0}) / 1000)); }
# show UNIT PROP...: one systemctl call, the values in P[PROP].
declare -A P
show() {
    local unit=$1 out k v; shift
    out=$(sctl show "${@/#/--property=}" "$unit") || return 1
    P=()
    while IFS='=' read -r k v; do P[$k]=$v; done <<<"$out"
}
# status_is PATTERN: gyrod's StatusText matches the glob PATTERN.
# shellcheck disable=SC2053
status_is() { show gyrod.service StatusText && [[ "${P[StatusText]}" == $1 ]]; }

# ---- start
T_S=$(now_ms)
sctl start gyrod.service || fatal "systemctl start gyrod.service failed: $(sctl status gyrod.service 2>&1 | tail -n 20)"
T_STARTED=$(now_ms)
show gyrod.service ActiveState SubState StatusText MainPID UID WatchdogUSec FragmentPath ExecStartPre \
    InactiveExitTimestampMonotonic ActiveEnterTimestampMonotonic
sd_start_ms=$(us_to_ms "${P[InactiveExitTimestampMonotonic]}" "${P[ActiveEnterTimestampMonotonic]}")
active=${P[ActiveState]}/${P[SubState]} status0=${P[StatusText]} pid0=${P[MainPID]}
uid=${P[UID]} wd=${P[WatchdogUSec]} frag=${P[FragmentPath]} pre=${P[ExecStartPre]}
check "active/running after start (READY=1)" test "$active" = active/running
check "StatusText from gyrod: 'running: ...'" test "${status0#running: }" != "$status0"
check "the unit is the installed one, unchanged" cmp -s systemd/gyrod.service "$frag"
check "DynamicUser: a dynamic UID (61184..65519)" test "$uid" -ge 61184 -a "$uid" -le 65519
check "WatchdogSec=2s in effect" test "$wd" = 2s
check "ExecStartPre ran gyrod --check-config, status 0" \
    test "${pre/*"--check-config $CONF"*"status=0"*/yes}" = yes
# The sandbox, seen from gyrod's own mount namespace.
mi=$(ins cat "/proc/$pid0/mountinfo") || mi=""
usrlocal=$(awk -v p="$PREFIX" '$5 == p { o = $6 } END { print o }' <<<"$mi")
tmpsrc=$(awk '$5 == "/tmp" { r = $4 } END { print r }' <<<"$mi")
check "ProtectSystem=strict: $PREFIX read-only for gyrod ($usrlocal)" test "${usrlocal%%,*}" = ro
check "PrivateTmp: gyrod's /tmp is private" test "${tmpsrc/*systemd-private-*gyrod.service*/yes}" = yes

# reload_seen JOURNAL_LINE STATUS: StatusText starts with STATUS (sok=1,
# polled first: it is the one that changes), and gyrod's own line is in the
# journal (jok=1).  gyrod also sends a STATUS every 10 s ("running: N
# cycles, ..."); when that has replaced the reload's STATUS before it could
# be read (a slow guest), the journal line and the summary's reload
# counters below are the evidence.
jhas_live() { local j; j=$(journal -u gyrod.service) && grep -qF -- "$1" <<<"$j"; }
reload_seen() {
    jok=0 sok=0 status_note=""
    if wait_for 10 "StatusText '$2'" status_is "$2*"; then
        sok=1 status_note=seen
    fi
    seen=${P[StatusText]}
    wait_for 20 "gyrod's '$1' in the journal" jhas_live "$1" && jok=1
    if [ "$sok" = 0 ] && [ "$jok" = 1 ] && [[ "$seen" == "running: "*" cycles, "* ]]; then
        sok=1 status_note="already replaced by the periodic STATUS"
    elif [ "$sok" = 0 ]; then
        status_note="'$seen'"
    fi
    show gyrod.service ActiveState SubState MainPID
}

# ---- reload: a valid change (a slower observer on channel 0)
ini_set_ch0_T "$CONF" 0.06
grep -q '^T = 0.06$' "$CONF" || fatal "could not edit $CONF"
sctl reload gyrod.service || fatal "systemctl reload gyrod.service failed"
applied="gyrod: reloaded $CONF: new design handed to the loop"
reload_seen "$applied" "running; configuration reloaded"
status1=$seen note1=$status_note
check "valid reload: gyrod applied it (journal: '$applied')" test "$jok" = 1
check "valid reload: StatusText says so ($status_note)" test "$sok" = 1
check "same MainPID after the reload" test "${P[MainPID]}" = "$pid0"

# ---- reload: an invalid change (a negative time constant)
sed -i 's/^T = 0.06$/T = -1/' "$CONF"
badline=$(grep -n '^T = -1$' "$CONF" | cut -d: -f1)
bad="$CONF:$badline: T: -1 is out of range"
sctl reload gyrod.service || fatal "systemctl reload gyrod.service (invalid config) failed"
reload_seen "gyrod: reload refused: $bad" "running; reload refused: $bad"
status2=$seen note2=$status_note
check "invalid reload: gyrod refused it with FILE:LINE (journal)" test "$jok" = 1
check "invalid reload: StatusText says so ($status_note)" test "$sok" = 1
check "still active/running after the refusal" test "${P[ActiveState]}/${P[SubState]}" = active/running
check "same MainPID after the refusal" test "${P[MainPID]}" = "$pid0"
sed -i 's/^T = -1$/T = 0.06/' "$CONF"

# ---- the watchdog: kicked, never tripped.  Stay running for at least
# three watchdog intervals (6 s) after the start.
show gyrod.service WatchdogTimestampMonotonic
w1=${P[WatchdogTimestampMonotonic]}
left=$((T_STARTED + 6500 - $(now_ms)))
[ "$left" -le 0 ] || sleep "$((left / 1000)).$(printf '%03d' $((left % 1000)))"
show gyrod.service WatchdogTimestampMonotonic NRestarts MainPID ActiveState
up_ms=$(($(now_ms) - T_STARTED))
w2=${P[WatchdogTimestampMonotonic]} nrestarts=${P[NRestarts]}
check "watchdog kicks arrive (WatchdogTimestamp moved by $(((w2 - w1) / 1000)) ms)" test "$w2" -gt "$w1"
check "NRestarts=0, same MainPID, active after ${up_ms} ms" \
    test "$nrestarts/${P[MainPID]}/${P[ActiveState]}" = "0/$pid0/active"

# ---- stop
t=$(now_ms)
sctl stop gyrod.service || fatal "systemctl stop gyrod.service failed"
stop_ms=$(($(now_ms) - t))
show gyrod.service ActiveState Result ExecMainPID ExecMainCode ExecMainStatus \
    ActiveExitTimestampMonotonic InactiveEnterTimestampMonotonic
stopped=${P[ActiveState]}/${P[Result]} mcode=${P[ExecMainCode]} mstatus=${P[ExecMainStatus]}
sd_stop_ms=$(us_to_ms "${P[ActiveExitTimestampMonotonic]}" "${P[InactiveEnterTimestampMonotonic]}")
check "inactive after stop, Result=success" test "$stopped" = inactive/success
check "the state is gyrod's (ExecMainPID ${P[ExecMainPID]} = MainPID $pid0)" test "${P[ExecMainPID]}" = "$pid0"
check "gyrod exited (ExecMainCode $mcode = CLD_EXITED) with status $mstatus" test "$mcode/$mstatus" = 1/0
check "stopped within TimeoutStopSec=5s (systemd: $sd_stop_ms ms; systemctl stop: $stop_ms ms)" \
    test "$sd_stop_ms" -lt 5000

# ---- a start with an invalid config fails in ExecStartPre
sed -i 's/^T = 0.06$/T = -1/' "$CONF"
bad_start=0
sctl start gyrod.service 2>/dev/null || bad_start=$?
sctl stop gyrod.service 2>/dev/null || true     # cancels Restart=on-failure
check "start with an invalid config refused (systemctl start status $bad_start)" test "$bad_start" -ne 0

# ---- [rt] under the unit's limits: LimitRTPRIO=99 and LimitMEMLOCK=infinity
# let the DynamicUser take SCHED_FIFO and mlockall (docs/daemon.md).  At
# 250 Hz, so a FIFO loop that overruns under TCG cannot starve the guest.
sed -i -e 's/^T = -1$/T = 0.06/' -e 's/^rate_hz = .*/rate_hz = 250/' \
    -e 's/^priority = .*/priority = 10/' -e 's/^mlock = .*/mlock = true/' "$CONF"
sctl reset-failed gyrod.service 2>/dev/null || true
rt_sched="" rt_lck=""
if sctl start gyrod.service; then
    show gyrod.service MainPID
    rt_sched=$(ins chrt -p "${P[MainPID]}" 2>&1 | sed -n 's/.*policy: //p; s/.*priority: / /p' | tr -d '\n')
    # shellcheck disable=SC2016
    rt_lck=$(ins awk '$1 == "VmLck:" { print $2 }' "/proc/${P[MainPID]}/status" 2>/dev/null)
    sctl stop gyrod.service || true
fi
check "[rt] priority = 10 under LimitRTPRIO=99: the loop runs SCHED_FIFO 10 ($rt_sched)" \
    test "$rt_sched" = "SCHED_FIFO 10"
check "[rt] mlock = true under LimitMEMLOCK=infinity: memory locked (VmLck ${rt_lck:-?} kB)" \
    test "${rt_lck:-0}" -gt 0

# ---- gyrod's own log in its StateDirectory ([log] dir = auto), GYROD_CONFIG first
logs=$(ins sh -c 'ls /var/lib/gyrod/ 2>/dev/null' | tr '\n' ' ')
first_ch=$(ins sh -c "'$PREFIX/bin/gyroctl' log2csv /var/lib/gyrod/gyrod-000001.lcm" 2>/dev/null |
    sed -n 2p | cut -d, -f1)
check "own log in StateDirectory /var/lib/gyrod (${logs:-none})" test -n "$logs"
check "own log starts with GYROD_CONFIG (${first_ch:-?})" test "$first_ch" = GYROD_CONFIG

# ---- a CAN interface that appears late: the unit retries every second,
# for ever (StartLimitIntervalSec=0), and the loop starts once it is there
sed -i 's/^interface = .*/interface = vcan9/' "$CONF"
ip link del vcan9 2>/dev/null || true
sctl reset-failed gyrod.service 2>/dev/null || true
sctl start --no-block gyrod.service
sleep 6
show gyrod.service ActiveState SubState NRestarts StartLimitIntervalUSec
late_wait=${P[ActiveState]}/${P[SubState]} late_restarts=${P[NRestarts]}
late_limit=${P[StartLimitIntervalUSec]}
# (an attempt takes ~3 s in the emulated guest: too few in 6 s to reach the
# default start limit, 5 in 10 s, so the property itself is checked too)
check "no interface for 6 s: still retrying ($late_wait, NRestarts $late_restarts), not failed" \
    test "${P[ActiveState]}" != failed -a "${P[NRestarts]:-0}" -ge 1
check "no start limit to give up at (StartLimitIntervalUSec=$late_limit)" test "$late_limit" = 0
t_link=$(now_ms)
ip link add vcan9 type vcan && ip link set vcan9 up
running() { show gyrod.service ActiveState SubState && test "${P[ActiveState]}/${P[SubState]}" = active/running; }
late_ok=0
wait_for 15 "gyrod active once vcan9 exists" running && late_ok=1
late_ms=$(($(now_ms) - t_link))
check "vcan9 created: active/running ${late_ms} ms later" test "$late_ok" = 1
sctl stop gyrod.service || true
ip link del vcan9 2>/dev/null || true
sed -i 's/^interface = .*/interface = vcan0/' "$CONF"

# ---- the journal: gyrod's stderr and stdout (its summary at the end)
journal -u gyrod.service >"$OUT/journal-gyrod.txt" 2>&1 || true
ins journalctl --no-pager -b -o short-monotonic >"$OUT/journal.txt" 2>&1 || true
check "journal: ExecStartPre's FILE:LINE on the invalid start" \
    test "$(grep -F -- "$bad" "$OUT/journal-gyrod.txt" | grep -vc 'reload refused')" -ge 1
check "journal: no [rt] fallback message" \
    test "$(grep -cE 'gyrod: (mlockall|SCHED_FIFO priority)' "$OUT/journal-gyrod.txt")" = 0
# priorities: sd-daemon "<N>" prefixes on gyrod's stderr (gyr_journal.h)
journal -u gyrod.service -p warning >"$OUT/journal-gyrod-warning.txt" 2>&1 || true
check "journalctl -p warning: the refused reload is there" \
    grep -qF "gyrod: reload refused: $bad" "$OUT/journal-gyrod-warning.txt"
check "journalctl -p warning: the applied reload (a notice) is not" \
    test "$(grep -cF "$applied" "$OUT/journal-gyrod-warning.txt")" = 0
check "journalctl -p err: the missing vcan9 (an error) is there" \
    test "$(journal -u gyrod.service -p err | grep -c 'vcan9')" -ge 1
check "journal: no watchdog timeout" test "$(grep -c 'gyrod.service: Watchdog timeout' "$OUT/journal.txt")" = 0
# gyrod's summary (stdout) when the first run's loop ended: the two reloads
# as the loop counted them, and the cycles it ran.
sum=$(grep '^{"program":"gyrod"' "$OUT/journal-gyrod.txt" | head -n 1 || true)
reloads=$(grep -o '"reload":{[^}]*}' <<<"$sum" || true)
cycles=$(grep -o '"cycles":[0-9]*' <<<"$sum" | head -n 1 | cut -d: -f2 || true)
check "summary: reload applied 1, refused 1 ($reloads)" \
    test "$reloads" = '"reload":{"applied":1,"refused":1}'
check "summary: the loop ran (${cycles:-no} cycles)" test "${cycles:-0}" -gt 1000

fails=0
for c in "${CHECKS[@]}"; do
    echo "$c"
    case "$c" in FAIL*) fails=$((fails + 1)) ;; esac
done
code=$((fails > 0 ? 1 : 0))

# ---- end the manager: `systemctl exit N` (exit.target), then the
# container's PID 1 exits with status N.
sctl exit "$code" || fatal "systemctl exit $code failed"
gone() { ! kill -0 "$UPID" 2>/dev/null; }
wait_for 30 "systemd to exit" gone || fatal "systemd did not exit after systemctl exit"
sdrc=0
wait "$UPID" || sdrc=$?
UPID="" SDPID=""
if [ "$sdrc" != "$code" ]; then echo "FAIL: systemd exited with status $sdrc, not $code"; code=1; fi
T_END=$(now_ms)

echo "result: systemd: install $((T_INST - T0)) ms, manager up $((T_BOOT - T_INST)) ms; start to READY $sd_start_ms ms (systemctl start $((T_STARTED - T_S)) ms): $active, UID $uid, StatusText '$status0'"
echo "result: systemd: reload applied: StatusText '$status1' ($note1); journal '$applied'"
echo "result: systemd: reload refused: StatusText '$status2' ($note2); journal 'gyrod: reload refused: $bad...'"
echo "result: systemd: watchdog $wd kicked for $up_ms ms, NRestarts $nrestarts; summary $reloads, ${cycles:-no} cycles"
echo "result: systemd: stop $sd_stop_ms ms (systemctl stop $stop_ms ms): $stopped, ExecMainCode $mcode ExecMainStatus $mstatus; invalid config: start refused (status $bad_start)"
echo "result: systemd: [rt] priority 10 + mlock as DynamicUser: ${rt_sched:-not started}, VmLck ${rt_lck:-?} kB"
echo "result: systemd: own log in /var/lib/gyrod: ${logs:-none}(first ${first_ch:-?}); late vcan9: $late_wait with NRestarts $late_restarts after 6 s, active ${late_ms} ms after the link appeared"
echo "result: systemd: journalctl -p warning: $(wc -l <"$OUT/journal-gyrod-warning.txt") lines"
echo "result: systemd: systemctl exit $code: manager exit status $sdrc; total $((T_END - T0)) ms"
exit "$code"
