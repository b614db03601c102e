#!/usr/bin/env bash
# Prepare an arm64 cross build: Debian's cross gcc and qemu-user, the arm64
# multiarch libraries that co-install (cmocka, glib), and liblcm, whose
# Debian packages are not Multi-Arch and so are unpacked into a sysroot
# outside the repo (/var/cache/gyrod-cross/sysroot-aarch64-linux-gnu).
# Then: make CROSS=aarch64-linux-gnu- unit
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then
	if command -v sudo >/dev/null 2>&1; then exec sudo "$0" "$@"; fi
	echo "cross-sysroot: run as root (apt-get needs it)" >&2
	exit 1
fi
export DEBIAN_FRONTEND=noninteractive
TRIPLE=aarch64-linux-gnu
ROOT=${GYROD_CROSS_CACHE:-/var/cache/gyrod-cross}
need=(gcc-$TRIPLE libc6-dev-arm64-cross qemu-user libcmocka-dev:arm64 libglib2.0-dev:arm64)
missing=()
for p in "${need[@]}"; do
	dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ] && [ -e "$ROOT/sysroot-$TRIPLE/usr/lib/$TRIPLE/liblcm.so" ] &&
	[ "${1:-}" != "--refresh" ]; then
	echo "cross-sysroot: ok ($ROOT/sysroot-$TRIPLE, already there; --refresh to redo)"
	exit 0
fi
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
	dpkg --add-architecture arm64
fi
apt-get update -q
apt-get install -y -q --no-install-recommends "${need[@]}"
mkdir -p "$ROOT/debs"
cd "$ROOT/debs"
rm -f liblcm*.deb
apt-get download liblcm1:arm64 liblcm-dev:arm64 2>/dev/null
rm -rf "$ROOT/sysroot-$TRIPLE"
for d in liblcm*.deb; do dpkg-deb -x "$d" "$ROOT/sysroot-$TRIPLE"; done
echo "cross-sysroot: ok ($ROOT/sysroot-$TRIPLE)"
