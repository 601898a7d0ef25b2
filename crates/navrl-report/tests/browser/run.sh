#!/usr/bin/env bash
# End-to-end test of the navrl report page in headless Chromium.
#
# Installs what is missing (Debian's chromium and nodejs/npm through apt, playwright-core
# through npm from the committed package-lock.json; playwright downloads no browser), builds
# reports from the committed fixture run folders, and runs report.test.mjs with node's test
# runner. Screenshots land in tests/browser/out/ (and in $NAVRL_SCREENSHOTS when set).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
crate="$(cd "$here/../.." && pwd)"
workspace="$(cd "$crate/../.." && pwd)"

apt_install() {
  if [ "$(id -u)" -ne 0 ]; then
    echo "run.sh: $* missing and not root; install it with apt-get" >&2
    exit 1
  fi
  if [ -z "${NAVRL_APT_UPDATED:-}" ]; then
    apt-get update -qq
    export NAVRL_APT_UPDATED=1
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

export CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
[ -x "$CHROMIUM" ] || apt_install chromium
command -v node >/dev/null && command -v npm >/dev/null || apt_install nodejs npm

if [ ! -f "$here/node_modules/playwright-core/package.json" ]; then
  (cd "$here" && npm ci --no-audit --no-fund --loglevel=error)
fi

out="$here/out"
mkdir -p "$out"
cd "$workspace"
cargo build --quiet -p navrl-report --example report
report="$workspace/target/debug/examples/report"
"$report" "$crate/fixtures/sapientino-3colors-seed1" "$crate/fixtures/sapientino-3colors-seed2" -o "$out/sapientino.html"
"$report" "$crate/fixtures/diffdrive-nav" -o "$out/diffdrive.html"
"$report" "$crate/fixtures/diffdrive-mission" -o "$out/mission.html"

cd "$here"
NAVRL_REPORT_OUT="$out" NAVRL_FIXTURES="$crate/fixtures" node --test report.test.mjs
