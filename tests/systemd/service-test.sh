#!/usr/bin/env bash
# The backseat Debian package and its systemd unit under a real systemd (issue 10
# acceptance; spec platforms.md §6). Run inside a throwaway VM whose PID 1 is the host
# tree's systemd:
#
#   bash ../shared/tools/vcan-vm --systemd -- bash tests/systemd/service-test.sh PATH.deb
#
# (tests/tests/systemd_service.rs does that). Everything it changes is in the guest's
# in-memory overlay and goes with the VM. In order, it:
#   1. installs the .deb (dpkg -i): the user, the conffile, the unit, not enabled;
#      `systemd-analyze verify` of the installed unit prints nothing;
#   2. turns on the test-only fault hook in /etc/backseat/vehicle.toml and checks the
#      file with `backseat check` as the backseat user;
#   3. adds a drop-in that brings vcan1 down and up with `ExecStartPre=+` (full
#      privileges), sends a CAN frame on vcan0 from the unit's own sandbox, checks that
#      the sandbox cannot reconfigure an interface (INSTALL.md, "CAN interfaces") and
#      cannot open a serial device the unit does not allow (DevicePolicy=closed);
#   4. `systemctl start`: active once READY=1 arrived, with a status line, as the
#      backseat user with no capabilities, WATCHDOG=1 arriving, the frame on vcan0;
#   5. pokes DEPLOY over MOOS and sees the mission run (NAV_X changes, the status line
#      changes, the .alog under /var/log/backseat grows);
#   6. stalls the helm (BACKSEAT_TEST_FAULT=helm_stall): WATCHDOG=1 stops, systemd
#      logs the watchdog timeout and restarts the daemon (NRestarts 1, a new PID), which
#      comes back undeployed, and may now open the serial device, through a
#      `DeviceAllow=` drop-in added before (INSTALL.md, "Serial devices");
#   7. reinstalls the package under the running daemon: it keeps running;
#   8. `systemctl stop`: STOPPING=1, exit status 0, Result=success;
#   9. purges the package: unit, binary, config, logs gone; the user stays.
# systemd's debug log (systemd-analyze log-level debug) shows every sd_notify message
# it receives, which is how READY=1, WATCHDOG=1 and STOPPING=1 are seen.
# Exit 0 on success; on failure the unit's status and journal go to stderr.
set -eEuo pipefail

DEB=${1:?usage: service-test.sh PATH_TO_BACKSEAT_DEB}
UNIT=backseat.service
MOOS=127.0.0.1:9000
CONF=/etc/backseat/vehicle.toml
DROPIN=/etc/systemd/system/backseat.service.d
WORK=$(mktemp -d)

step() { printf '== [%3ds] %s\n' "$SECONDS" "$*"; }
diag() {
    {
        echo "---- systemctl status"
        systemctl status --no-pager -l "$UNIT" || true
        echo "---- journal of $UNIT (last 120 lines)"
        journalctl --no-pager -o short-monotonic -u "$UNIT" |
            grep -vE 'Bind-mount|namespace mount|Followed (source|mount entry)|Successfully mounted|mount_setattr|is duplicate|made redundant|unit-root' |
            tail -n 120 || true
    } >&2
}
fail() {
    echo "FAIL [${SECONDS}s]: $*" >&2
    diag
    exit 1
}
# Any failure exits 1 (never 77, which the caller would take for "no VM here").
trap 'echo "FAIL [${SECONDS}s]: line $LINENO: exit $?" >&2' ERR
on_exit() {
    local rc=$?
    [ "$rc" = 0 ] || { [ "$rc" = 1 ] || diag; exit 1; }
}
trap on_exit EXIT
prop() { systemctl show -P "$1" "$UNIT"; }
# wait_for SECONDS WHAT COMMAND...: poll COMMAND (every 0.2 s) until it succeeds. The
# arguments are expanded once, so COMMAND is one of the predicates below, never
# `test "$(...)"`.
wait_for() {
    local limit=$1 what=$2
    shift 2
    local end=$((SECONDS + limit))
    until "$@"; do
        [ "$SECONDS" -lt "$end" ] || fail "no $what within ${limit}s"
        sleep 0.2
    done
}
# The unit's journal since the cursor in $1 (systemd's messages about it included).
journal_since() { journalctl --no-pager -o short-monotonic -u "$UNIT" --after-cursor="$1"; }
cursor() { journalctl -n 0 --show-cursor -q | sed -n 's/^-- cursor: //p'; }
# sd_notify messages of the daemon that systemd logged since the cursor $1 with the
# key $2 (READY, WATCHDOG, STATUS, STOPPING).
notified() { journal_since "$1" | grep -E "Got notification message from PID [0-9]+ \(.*$2=" || true; }
# One variable's value as `backseat scope --once` prints it ("n/a" before any mail).
scope_value() {
    backseat scope "$MOOS" "$1" --once --period-ms 500 | awk -v v="$1" '$1 == v { print $2 }'
}
# True once NAV_X has a value other than $x0.
nav_x_moved() {
    local x
    x=$(scope_value NAV_X)
    [ -n "$x" ] && [ "$x" != n/a ] && [ "$x" != "$x0" ]
}
prop_is() { [ "$(prop "$1")" = "$2" ]; }
has_notified() { [ -n "$(notified "$1" "$2")" ]; }
alog_grew() { [ "$(alog_bytes)" -gt "$1" ]; }
status_is() { [ "$(prop StatusText)" = "$1" ]; }
status_is_not() { [ "$(prop StatusText)" != "$1" ]; }
active_running() { [ "$(prop ActiveState)/$(prop SubState)" = active/running ]; }
# The monotonic times (s) of the WATCHDOG=1 messages since the cursor $1 from PID $2.
watchdog_times() {
    notified "$1" WATCHDOG | grep "from PID $2 " | sed -E 's/^\[ *([0-9.]+)\].*/\1/'
}
alog_bytes() { find /var/log/backseat -name '*.alog' -type f -printf '%s\n' | awk '{ s += $1 } END { print s + 0 }'; }

# ---------------------------------------------------------------------------------
step "1. install $(basename "$DEB")"
[ -d /run/systemd/system ] || fail "not under systemd (run through vcan-vm --systemd)"
[ -f "$DEB" ] || fail "$DEB not found"
dpkg -i "$DEB" >"$WORK/dpkg.log" 2>&1 || { cat "$WORK/dpkg.log" >&2; fail "dpkg -i failed"; }
id backseat | grep -q '(dialout)' || fail "backseat user missing or not in dialout: $(id backseat 2>&1)"
[ "$(stat -c %U:%G:%a /var/log/backseat)" = backseat:backseat:750 ] ||
    fail "/var/log/backseat: $(stat -c %U:%G:%a /var/log/backseat)"
dpkg-query -W -f='${Conffiles}\n' backseat | grep -q " $CONF " || fail "$CONF is not a conffile"
[ -x /usr/bin/backseat ] || fail "/usr/bin/backseat missing"
[ "$(systemctl is-enabled "$UNIT" || true)" = disabled ] ||
    fail "the package enabled the unit: $(systemctl is-enabled "$UNIT")"
[ "$(prop ActiveState)" = inactive ] || fail "the package started the unit"
systemd-analyze verify --man=no --generators=no "$UNIT" 2>"$WORK/verify.err" ||
    fail "systemd-analyze verify failed: $(cat "$WORK/verify.err")"
[ ! -s "$WORK/verify.err" ] || fail "systemd-analyze verify: $(cat "$WORK/verify.err")"

step "2. the fault hook on in $CONF, checked as the backseat user"
# As an operator would edit it: any test_hooks line out, `test_hooks = true` under the
# [faults] header (added at the end if there is none).
sed -i -E '/^[[:space:]]*test_hooks[[:space:]]*=/d' "$CONF"
if grep -qE '^[[:space:]]*\[faults\]' "$CONF"; then
    sed -i -E 's/^[[:space:]]*\[faults\].*/&\ntest_hooks = true/' "$CONF"
else
    printf '\n[faults]\ntest_hooks = true\n' >>"$CONF"
fi
runuser -u backseat -- backseat check "$CONF" >"$WORK/check.log" 2>&1 ||
    { cat "$WORK/check.log" >&2; fail "backseat check $CONF failed"; }

step "3. a drop-in: vcan1 set up by ExecStartPre=+; from the sandbox a CAN frame and a tty"
# The unit's sandbox, tried by ExecStartPost= lines (they run as the daemon does: same
# user, no capabilities, same seccomp, namespaces and device policy): it sends a CAN
# frame on vcan0, cannot reconfigure vcan1, and may open the serial device
# /dev/backseat-test-tty (a symlink to the console's /dev/ttyS0, group dialout as udev
# would make it) only once a drop-in allows it ($EXPECT_TTY: denied, then allowed).
# (busybox's ip, because iproute2's exits at once, silently, in this sandbox: it drops
# capabilities with capset(2), which the unit's seccomp filter refuses.)
chgrp dialout /dev/ttyS0
chmod 660 /dev/ttyS0
ln -sfn ttyS0 /dev/backseat-test-tty
mkdir -p "$DROPIN"
cat >"$DROPIN/00-test-sandbox.conf" <<'EOF'
[Service]
# The unit's 5 s is meant for a vehicle's computer. Under software emulation on a
# loaded 2-core host the helm loop's keep-alives have come 4.9 s apart; twice the
# margin keeps the test to the stall it causes.
WatchdogSec=10s
Environment=EXPECT_TTY=denied
ExecStartPre=+/sbin/ip link set vcan1 down
ExecStartPre=+/sbin/ip link set vcan1 up
ExecStartPost=/usr/bin/cansend vcan0 5A1#BAC5EA7000000001
ExecStartPost=/bin/sh -c 'if e=$(/bin/busybox ip link set vcan1 down 2>&1); then echo "the sandbox reconfigured vcan1" >&2; exit 1; fi; case $e in *"Operation not permitted"*) ;; *) echo "$e" >&2; exit 1 ;; esac'
ExecStartPost=/bin/sh -c 'if e=$(dd if=/dev/backseat-test-tty count=0 iflag=nonblock 2>&1); then r=allowed; else case $e in *"Operation not permitted"*) r=denied ;; *) echo "$e" >&2; exit 1 ;; esac; fi; echo "serial device $r"; [ "$r" = "$EXPECT_TTY" ]'
EOF
systemctl daemon-reload
# Debug logging of PID 1: every notification message the unit sends is logged.
systemd-analyze log-level debug
timeout 120 candump -n 1 -L vcan0,5A1:7FF >"$WORK/can.log" 2>&1 &
candump_pid=$!

step "4. systemctl start (returns on READY=1)"
c0=$(cursor)
t0=$SECONDS
systemctl start "$UNIT" || fail "systemctl start failed"
step "   started in $((SECONDS - t0))s"
[ "$(prop ActiveState)/$(prop SubState)" = active/running ] ||
    fail "not active/running: $(prop ActiveState)/$(prop SubState)"
[ -n "$(notified "$c0" READY)" ] || fail "no READY=1 received"
pid1=$(prop MainPID)
[ "$pid1" -gt 0 ] || fail "no main PID"
[ -n "$(prop StatusText)" ] || fail "no STATUS= after READY=1"
echo "   StatusText at READY=1: $(prop StatusText)"
[ "$(prop NRestarts)" = 0 ] || fail "NRestarts $(prop NRestarts) after the first start"
grep -qE '^Uid:[[:space:]]+'"$(id -u backseat)"'[[:space:]]' "/proc/$pid1/status" ||
    fail "the daemon does not run as backseat: $(grep Uid "/proc/$pid1/status")"
grep -qE '^CapEff:[[:space:]]+0+$' "/proc/$pid1/status" ||
    fail "the daemon has capabilities: $(grep CapEff "/proc/$pid1/status")"
wait_for 30 "WATCHDOG=1 from the helm loop" has_notified "$c0" WATCHDOG
status0=$(prop StatusText)
echo "   StatusText with the helm running: $status0"
journal_since "$c0" | grep -q 'serial device denied' || fail "no serial device check at the first start"
wait "$candump_pid" || fail "no CAN frame from the sandboxed ExecStartPost: $(cat "$WORK/can.log")"
grep -q '5A1#BAC5EA7000000001' "$WORK/can.log" || fail "wrong CAN frame: $(cat "$WORK/can.log")"

step "5. deploy over MOOS; the mission runs"
x0=$(scope_value NAV_X)
bytes0=$(alog_bytes)
backseat poke "$MOOS" DEPLOY=true MOOS_MANUAL_OVERRIDE=false >"$WORK/poke.log" 2>&1 ||
    { cat "$WORK/poke.log" >&2; fail "backseat poke DEPLOY failed"; }
wait_for 60 "change of NAV_X after DEPLOY (was $x0)" nav_x_moved
wait_for 30 "status line change after DEPLOY (was: $status0)" status_is_not "$status0"
echo "   NAV_X $x0 -> $(scope_value NAV_X), MODE $(scope_value MODE)"
echo "   StatusText: $(prop StatusText)"
wait_for 30 ".alog growth under /var/log/backseat (was ${bytes0} bytes)" alog_grew "$bytes0"

# The helm loop's keep-alives so far: at least two, never further apart than
# WatchdogSec (systemd would have restarted the daemon otherwise).
mapfile -t wd < <(watchdog_times "$c0" "$pid1")
[ "${#wd[@]}" -ge 2 ] || fail "only ${#wd[@]} WATCHDOG=1 messages before the stall"
printf '%s\n' "${wd[@]}" | awk -v wsec="$(prop WatchdogUSec)" '
    NR > 1 { d = $1 - p; s += d; if (d > m) m = d } { p = $1 }
    END { printf "   WATCHDOG=1: %d messages, mean interval %.2fs, longest %.2fs (WatchdogSec %s)\n", NR, s / (NR - 1), m, wsec }'
[ "$(prop NRestarts)" = 0 ] || fail "restarted before the stall (NRestarts $(prop NRestarts))"

step "6. stall the helm: systemd's watchdog restarts the daemon"
# The restarted daemon may open the serial device (INSTALL.md, "Serial devices"). This
# drop-in sorts after 00-test-sandbox.conf, so its EXPECT_TTY wins.
cat >"$DROPIN/serial-devices.conf" <<'EOF'
[Service]
DeviceAllow=/dev/backseat-test-tty r
Environment=EXPECT_TTY=allowed
EOF
systemctl daemon-reload
c1=$(cursor)
t1=$SECONDS
backseat poke "$MOOS" BACKSEAT_TEST_FAULT=helm_stall >"$WORK/poke.log" 2>&1 ||
    { cat "$WORK/poke.log" >&2; fail "backseat poke BACKSEAT_TEST_FAULT failed"; }
wait_for 60 "restart (NRestarts 1)" prop_is NRestarts 1
wait_for 60 "active daemon after the restart" active_running
step "   restarted in $((SECONDS - t1))s"
pid2=$(prop MainPID)
[ "$pid2" != "$pid1" ] || fail "same main PID $pid1 after the restart"
journal_since "$c1" | grep -q 'Watchdog timeout' || fail "no watchdog timeout in the journal"
journal_since "$c1" | grep -E 'Watchdog timeout|Main process exited|Scheduled restart' | sed 's/^/   /'
last_wd=$(watchdog_times "$c0" "$pid1" | tail -n 1)
timeout_at=$(journal_since "$c1" | grep -m1 'Watchdog timeout' | sed -E 's/^\[ *([0-9.]+)\].*/\1/')
[ -z "$last_wd" ] || awk -v a="$last_wd" -v b="$timeout_at" \
    'BEGIN { printf "   last WATCHDOG=1 of PID '"$pid1"' to the timeout: %.2fs (journal times)\n", b - a }'
[ -n "$(notified "$c1" READY)" ] || fail "no READY=1 from the restarted daemon"
journal_since "$c1" | grep -q 'serial device allowed' || fail "DeviceAllow= drop-in did not allow the tty"
# A restarted daemon waits for a new deploy, as the first one did.
wait_for 30 "the restarted daemon's status back to the undeployed one ($status0)" \
    status_is "$status0"

step "7. reinstall the package under the running daemon"
dpkg -i "$DEB" >"$WORK/dpkg.log" 2>&1 || { cat "$WORK/dpkg.log" >&2; fail "reinstall failed"; }
grep -q 'restart it when the vehicle is safe' "$WORK/dpkg.log" ||
    fail "no notice that the old daemon still runs: $(cat "$WORK/dpkg.log")"
[ "$(prop MainPID)" = "$pid2" ] && [ "$(prop ActiveState)" = active ] ||
    fail "the upgrade stopped or restarted the daemon"
grep -q 'test_hooks = true' "$CONF" || fail "the upgrade replaced the edited conffile"

step "8. systemctl stop: STOPPING=1, exit 0"
c2=$(cursor)
t2=$SECONDS
systemctl stop "$UNIT"
step "   stopped in $((SECONDS - t2))s"
[ -n "$(notified "$c2" STOPPING)" ] || fail "no STOPPING=1 received"
[ "$(prop ActiveState)" = inactive ] || fail "not inactive after stop: $(prop ActiveState)"
[ "$(prop Result)" = success ] || fail "Result=$(prop Result) after stop"
[ "$(prop ExecMainStatus)" = 0 ] || fail "exit status $(prop ExecMainStatus) after stop"
journal_since "$c2" | grep -E 'STOPPING=1|Main process exited|Deactivated' | sed 's/^/   /'
journal_since "$c2" | awk '
    /STOPPING=1/ && !a { a = substr($1 $2, 2) + 0 }
    /Main process exited/ && !b { b = substr($1 $2, 2) + 0 }
    END { if (a && b) printf "   STOPPING=1 to exit: %.2fs (journal times)\n", b - a }'
systemd-analyze log-level info

step "9. purge the package"
rm -rf "$DROPIN"
dpkg --purge backseat >"$WORK/dpkg.log" 2>&1 || { cat "$WORK/dpkg.log" >&2; fail "purge failed"; }
for p in /usr/bin/backseat /usr/lib/systemd/system/backseat.service "$CONF" /var/log/backseat /var/lib/backseat; do
    [ ! -e "$p" ] || fail "$p still there after purge"
done
id backseat >/dev/null || fail "the purge removed the backseat user"

step "PASS"
