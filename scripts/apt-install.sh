#!/usr/bin/env bash
# apt-install.sh WHO NEED=PACKAGE...: install the Debian packages whose NEED is missing, where
# NEED is a command (looked up on PATH, /usr/sbin and /sbin included) or an absolute path
# (must be executable). Idempotent and quiet: does nothing when every NEED is there. Needs root
# (apt-get); otherwise prints one line naming WHO and the packages, and exits 1. The shared body
# of install-drill-deps.sh and install-browser-deps.sh.
set -euo pipefail
export PATH="$PATH:/usr/sbin:/sbin"  # ip and nft live there; a non-login root PATH may lack them

who="$1"; shift
present() { if [[ "$1" == /* ]]; then [ -x "$1" ]; else command -v "$1" >/dev/null 2>&1; fi; }

missing=()
for spec in "$@"; do
    present "${spec%%=*}" || missing+=("${spec#*=}")
done
[ "${#missing[@]}" -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    echo "$who: need root to install ${missing[*]} (apt-get)" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null 2>&1; then
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
for spec in "$@"; do
    present "${spec%%=*}" || { echo "$who: ${spec%%=*} still missing" >&2; exit 1; }
done
