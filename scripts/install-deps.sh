#!/usr/bin/env bash
# Install what gyrod needs to build, test and run its demo on Debian 12.
# Runs apt-get as root (through sudo when started as a user).  Idempotent.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

pkgs=(
	build-essential pkg-config            # the C toolchain
	libcmocka-dev                         # unit tests
	liblcm-dev liblcm-bin liblcm-java     # LCM: C library, lcm-gen/lcm-logger, lcm.jar
	libglib2.0-dev                        # lcm.pc requires glib-2.0
	libjchart2d-java default-jdk          # lcm-spy's charts; javac and AWT for lcm-spy
	xvfb                                  # lcm-spy under a virtual display in the tests
	can-utils iproute2                    # candump/cansend, ip link add ... type vcan
	procps                                # pgrep (run-all's leftover check), sysctl (LCM buffers)
	systemd                               # guest_systemd: the guest's systemd runs gyrod.service
	qemu-system-x86 busybox-static kmod cpio   # the vcan guest (scripts/vcan-run.sh)
	gnuplot-nox                           # plots
	valgrind rt-tests                     # make bench: callgrind, cyclictest
	clang                                 # libFuzzer harnesses (make test runs them briefly)
	libclang-rt-dev                       # ... and their runtime (libclang_rt.fuzzer, a
	                                      # Recommends of clang, so not pulled in here)
	python3 python3-pip                   # the DBC cross-check (cantools, from PyPI)
)

if [ "$(id -u)" -ne 0 ]; then
	if command -v sudo >/dev/null 2>&1; then
		exec sudo "$0" "$@"
	fi
	echo "install-deps: run as root (apt-get needs it)" >&2
	exit 1
fi
missing=()
for p in "${pkgs[@]}"; do
	dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
	apt-get update -q
	apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
if ! python3 -c 'import cantools' 2>/dev/null; then
	python3 -m pip install -q cantools 2>/dev/null ||
		python3 -m pip install -q --break-system-packages cantools
fi
# make test also builds for the flight computer's ARM CPU and runs the unit
# tests under qemu-user (make cross-test).
if [ "$(dpkg --print-architecture)" = amd64 ] && [ "${GYROD_NO_CROSS:-0}" != 1 ]; then
	"$(dirname "$0")/cross-sysroot.sh"
fi
echo "install-deps: ok"
