#!/usr/bin/env bash
# Install what the live page's browser test (tests/live) needs from Debian's packages: chromium
# and chromium-driver (selenium drives /usr/bin/chromium through /usr/bin/chromedriver; it is
# told both paths, so selenium-manager downloads nothing). Idempotent and quiet; needs root
# (scripts/apt-install.sh).
exec bash "$(dirname "$0")/apt-install.sh" install-browser-deps \
    /usr/bin/chromium=chromium /usr/bin/chromedriver=chromium-driver
