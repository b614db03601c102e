#!/usr/bin/env bash
# bench/tools.sh - make sure the bench's tools are here: valgrind (callgrind
# and <valgrind/callgrind.h>), rt-tests (cyclictest), util-linux (chrt),
# python3.  Installs the missing Debian packages when run as root (through
# sudo otherwise); scripts/install-deps.sh covers the rest of the project.
set -euo pipefail
missing=()
command -v valgrind >/dev/null 2>&1 && [ -r /usr/include/valgrind/callgrind.h ] || missing+=(valgrind)
command -v cyclictest >/dev/null 2>&1 || missing+=(rt-tests)
command -v chrt >/dev/null 2>&1 || missing+=(util-linux)
command -v python3 >/dev/null 2>&1 || missing+=(python3)
[ ${#missing[@]} -eq 0 ] && exit 0
echo "bench-tools: installing ${missing[*]}" >&2
SUDO=()
if [ "$(id -u)" -ne 0 ]; then
	command -v sudo >/dev/null 2>&1 || { echo "bench-tools: need root for apt-get: ${missing[*]}" >&2; exit 1; }
	SUDO=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}" ||
	{ "${SUDO[@]}" apt-get update -q && "${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"; }
