#!/usr/bin/env bash
# Install what the fault drill (`swarmot drill`) needs from Debian's packages: nftables (the
# `nft` command, for packet loss inside drone namespaces) and iproute2 (`ip netns`, veth,
# bridge). Idempotent and quiet; needs root (scripts/apt-install.sh).
exec bash "$(dirname "$0")/apt-install.sh" install-drill-deps nft=nftables ip=iproute2
