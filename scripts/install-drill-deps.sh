#!/usr/bin/env bash
# Install what the fault drill (`swarmot drill`) needs from Debian's packages: nftables (the
# `nft` command, for packet loss inside drone namespaces) and iproute2 (`ip netns`, veth,
# bridge). Idempotent and quiet: does nothing when both commands are already there.
# Needs root (apt-get); prints one line and exits 1 otherwise.
set -euo pipefail
export PATH="$PATH:/usr/sbin:/sbin"  # ip and nft live there; a non-login root PATH may lack them

missing=()
command -v nft >/dev/null 2>&1 || missing+=(nftables)
command -v ip >/dev/null 2>&1 || missing+=(iproute2)
[ "${#missing[@]}" -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    echo "install-drill-deps: need root to install ${missing[*]} (apt-get)" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null 2>&1; then
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
for cmd in nft ip; do
    command -v "$cmd" >/dev/null 2>&1 || { echo "install-drill-deps: $cmd still missing" >&2; exit 1; }
done
