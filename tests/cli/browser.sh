# Sourced by the headless-Chromium tests after `set -uo pipefail`, with BUILD_DIR and SOURCE_DIR
# as $1 and $2: sets build, src, fmeanet, browser, a scratch folder work (removed on exit) and
# the browser's flags, and sources check.sh. Exits 77 (ctest: skipped) when chromium is not
# installed; scripts/install-deps.sh, which `make test` runs first, installs it.
build=$1
src=$2
fmeanet=$build/cli/fmeanet
browser=$(command -v chromium || command -v chromium-browser || true)
if [[ -z "$browser" ]]; then
  echo "SKIP: chromium is not installed (scripts/install-deps.sh installs Debian's chromium)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$src/tests/cli/check.sh"
flags=(--headless --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run
       --user-data-dir="$work/profile" --enable-logging=stderr --v=0)
