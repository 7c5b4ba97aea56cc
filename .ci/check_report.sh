#!/usr/bin/env bash
# Opens DIR/report.html in headless Chromium (Debian's `chromium` package) and fails when an
# image did not load, the page's self-check did not pass, or the page logged a script error.
# Writes a screenshot OUTSIDE the repository: ${TMPDIR:-/tmp}/handover-report-check/report.png.
#
# Usage: .ci/check_report.sh DIR
# Installs chromium with apt-get only when /usr/bin/chromium is missing (needs root).
set -euo pipefail

dir=${1:?usage: .ci/check_report.sh DIR}
page=$(cd "$dir" && pwd)/report.html
[[ -f $page ]] || { echo "check_report: $page does not exist" >&2; exit 1; }

chromium=/usr/bin/chromium
if [[ ! -x $chromium ]]; then
    echo "check_report: installing chromium (apt-get)" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi

out=${TMPDIR:-/tmp}/handover-report-check
mkdir -p "$out"
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT

flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
       --disable-background-networking --disable-component-update --disable-sync
       --disable-extensions --disable-default-apps --mute-audio
       --user-data-dir="$profile" --enable-logging=stderr --v=0
       --virtual-time-budget=15000)

# 1. The DOM after load: the inline script records its verdict on <body>.
set +e
timeout 120 "$chromium" "${flags[@]}" --dump-dom "file://$page" >"$out/dom.html" 2>"$out/chromium.log"
rc=$?
set -e
if [[ $rc -ne 0 ]]; then
    echo "check_report: chromium exited with $rc (log: $out/chromium.log)" >&2
    tail -n 20 "$out/chromium.log" >&2
    exit 1
fi

body=$(grep -o '<body[^>]*>' "$out/dom.html" | head -n 1 || true)
echo "check_report: $body"
fail=0
if ! grep -q 'data-report-ok="true"' <<<"$body"; then
    echo "check_report: the page's self-check did not pass (missing images or script errors)" >&2
    fail=1
fi
if grep -q 'data-bad-images="[^"]' <<<"$body"; then
    echo "check_report: images that did not load: $(grep -o 'data-bad-images="[^"]*"' <<<"$body")" >&2
    fail=1
fi
# Console messages from the page are logged as "CONSOLE(...)" / "Uncaught ..." lines.
if grep -E 'Uncaught|CONSOLE.*(Error|error)|ERR_FILE_NOT_FOUND' "$out/chromium.log" >"$out/errors.txt"; then
    echo "check_report: the page logged errors:" >&2
    cat "$out/errors.txt" >&2
    fail=1
fi

# 2. A screenshot for people (not a pass/fail criterion).
profile2=$(mktemp -d)
timeout 120 "$chromium" "${flags[@]/--user-data-dir=$profile/--user-data-dir=$profile2}" \
    --hide-scrollbars --window-size=1400,2400 --screenshot="$out/report.png" "file://$page" \
    >/dev/null 2>>"$out/chromium.log" || echo "check_report: screenshot failed (ignored)" >&2
rm -rf "$profile2"
[[ -f $out/report.png ]] && echo "check_report: screenshot $out/report.png"

if [[ $fail -ne 0 ]]; then
    exit 1
fi
images=$(grep -o 'data-images="[0-9]*"' <<<"$body" | grep -o '[0-9]*')
echo "check_report: OK, $images images loaded, no script errors"
