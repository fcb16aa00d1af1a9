#!/usr/bin/env bash
# Headless browser for the viewer tests: Debian's chromium (playwright cannot download browsers here) and
# playwright-core, which drives it, installed into .ci/node_modules (git-ignored). Idempotent and quiet.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PLAYWRIGHT_CORE_VERSION="${PLAYWRIGHT_CORE_VERSION:-1.66.0}"

if ! command -v chromium >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi

if [ ! -f "$here/node_modules/playwright-core/package.json" ]; then
    command -v npm >/dev/null 2>&1 || { echo "install_browser.sh: npm not found (install nodejs)" >&2; exit 1; }
    npm install --prefix "$here" --no-save --no-audit --no-fund --loglevel=error \
        "playwright-core@$PLAYWRIGHT_CORE_VERSION" >/dev/null
fi
