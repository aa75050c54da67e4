#!/usr/bin/env bash
# Installs Debian's headless-capable Chromium for the browser test of the animation page
# (tests/tests/animation_page.rs). Idempotent: does nothing when /usr/bin/chromium is there.
# Needs root and Debian's package archive; no browser download of any other kind.
set -euo pipefail

if command -v chromium >/dev/null 2>&1; then
    echo "chromium already installed: $(chromium --version 2>/dev/null || echo '?')"
    exit 0
fi

export DEBIAN_FRONTEND=noninteractive
# .ci/run updates the package lists once for every service it installs (APT_UPDATED=1).
[ -n "${APT_UPDATED:-}" ] || apt-get update -q
apt-get install -y -q --no-install-recommends chromium fonts-dejavu-core
chromium --version
