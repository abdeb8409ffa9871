#!/usr/bin/env bash
# Install what the live page's browser test (tests/live) needs from Debian's packages: chromium
# and chromium-driver (selenium drives /usr/bin/chromium through /usr/bin/chromedriver; it is
# told both paths, so selenium-manager downloads nothing). Idempotent and quiet: does nothing
# when both are already there. Needs root (apt-get); prints one line and exits 1 otherwise.
set -euo pipefail

missing=()
[ -x /usr/bin/chromium ] || missing+=(chromium)
[ -x /usr/bin/chromedriver ] || missing+=(chromium-driver)
[ "${#missing[@]}" -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    echo "install-browser-deps: need root to install ${missing[*]} (apt-get)" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null 2>&1; then
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
for f in /usr/bin/chromium /usr/bin/chromedriver; do
    [ -x "$f" ] || { echo "install-browser-deps: $f still missing" >&2; exit 1; }
done
