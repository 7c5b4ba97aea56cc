#!/usr/bin/env bash
# Opens the pages of an output folder in headless Chromium (Debian's `chromium` package) at a
# 1400 px window and fails when, on any page:
#   - an image did not load, or the page logged a script error;
#   - anything is wider than the window (the document, an element past its edges, or a box
#     whose content overflows it, table containers included);
#   - a table comes before the findings section (`#findings`, required on every report.html);
#   - a link or image does not resolve: `#fragment` links without a target, network links,
#     local files that do not exist.
# The pages are DIR/report.html (required), DIR/modes.html and DIR/*/report.html (when they
# exist). Each page's inline self-check script records its verdict on <body> (see the
# handover_report crate, module html); this script reads it from the DOM after load and tests
# that every local file the page refers to exists.
# Writes a screenshot of DIR/report.html OUTSIDE the repository:
# ${CHECK_REPORT_OUT:-${TMPDIR:-/tmp}/handover-report-check}/report.png
# (CHECK_REPORT_SCREENSHOT=0 skips it).
#
# Usage: .ci/check_report.sh DIR
#        .ci/check_report.sh --ensure-chromium   (only install chromium if it is missing)
# Installs chromium with apt-get only when /usr/bin/chromium is missing (needs root).
set -euo pipefail

chromium=/usr/bin/chromium
ensure_chromium() {
    if [[ ! -x $chromium ]]; then
        echo "check_report: installing chromium (apt-get)" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    fi
}

if [[ ${1:-} == --ensure-chromium ]]; then
    ensure_chromium
    exit 0
fi

dir=${1:?usage: .ci/check_report.sh DIR}
dir=$(cd "$dir" && pwd)
[[ -f $dir/report.html ]] || { echo "check_report: $dir/report.html does not exist" >&2; exit 1; }
ensure_chromium

out=${CHECK_REPORT_OUT:-${TMPDIR:-/tmp}/handover-report-check}
mkdir -p "$out"
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT

flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
       --disable-background-networking --disable-component-update --disable-sync
       --disable-extensions --disable-default-apps --mute-audio
       --user-data-dir="$profile" --enable-logging=stderr --v=0
       --virtual-time-budget=15000 --window-size=1400,1000)

# The value of attribute $2 in the tag $1 ("" when absent), entities of the DOM dump decoded.
attr() {
    local v
    v=$(grep -o " $2=\"[^\"]*\"" <<<"$1" | head -n 1 | sed -e "s/^ $2=\"//" -e 's/"$//' || true)
    v=${v//&quot;/\"}
    v=${v//&lt;/<}
    v=${v//&gt;/>}
    v=${v//&#39;/\'}
    printf '%s' "${v//&amp;/&}"
}

# A file:// URL's path: without query or fragment, percent-decoded.
url_path() {
    local p=${1#file://}
    p=${p%%#*}
    p=${p%%\?*}
    printf '%b' "${p//%/\\x}"
}

fail=0
pages=("$dir/report.html")
[[ -f $dir/modes.html ]] && pages+=("$dir/modes.html")
for p in "$dir"/*/report.html; do
    [[ -f $p ]] && pages+=("$p")
done

for page in "${pages[@]}"; do
    name=${page#"$dir"/}
    stem=${name//\//_}
    stem=${stem%.html}
    page_fail=0
    bad() { echo "check_report: $name: $*" >&2; page_fail=1; }

    # 1. The DOM after load at a 1400 px window: the inline script records its verdict on <body>.
    set +e
    timeout 120 "$chromium" "${flags[@]}" --dump-dom "file://$page" >"$out/$stem.dom.html" 2>"$out/$stem.chromium.log"
    rc=$?
    set -e
    if [[ $rc -ne 0 ]]; then
        bad "chromium exited with $rc (log: $out/$stem.chromium.log)"
        tail -n 20 "$out/$stem.chromium.log" >&2
        fail=1
        continue
    fi
    body=$(grep -o '<body[^>]*>' "$out/$stem.dom.html" | head -n 1 || true)
    [[ $(attr "$body" data-report-ok) == true ]] \
        || bad "the page's self-check did not pass (data-report-ok=\"$(attr "$body" data-report-ok)\")"
    [[ -z $(attr "$body" data-bad-images) ]] || bad "images that did not load: $(attr "$body" data-bad-images)"
    [[ $(attr "$body" data-script-errors) == 0 ]] || bad "script errors: $(attr "$body" data-script-errors)"
    [[ -z $(attr "$body" data-overflow) ]] \
        || bad "wider than the $(attr "$body" data-viewport) px window: $(attr "$body" data-overflow)"
    [[ $(attr "$body" data-order-ok) == true ]] || bad "a table comes before the findings section"
    if [[ ${name##*/} == report.html && $(attr "$body" data-findings) != true ]]; then
        bad "no findings section (#findings)"
    fi
    [[ -z $(attr "$body" data-bad-links) ]] || bad "links without a target or to the network: $(attr "$body" data-bad-links)"
    # Console messages from the page are logged as "CONSOLE(...)" / "Uncaught ..." lines.
    if grep -E 'Uncaught|CONSOLE.*(Error|error)|ERR_FILE_NOT_FOUND' "$out/$stem.chromium.log" >"$out/$stem.errors.txt"; then
        bad "the page logged errors: $(cat "$out/$stem.errors.txt")"
    fi

    # 2. Every local file the page links to or shows exists.
    read -r -a links <<<"$(attr "$body" data-links)"
    missing=()
    for u in "${links[@]}"; do
        if [[ $u != file://* ]]; then
            missing+=("$u (not a local file)")
        elif [[ ! -e $(url_path "$u") ]]; then
            missing+=("$(url_path "$u")")
        fi
    done
    ((${#missing[@]} == 0)) || bad "links to files that do not exist: ${missing[*]}"

    if [[ $page_fail -eq 0 ]]; then
        echo "check_report: $name OK at $(attr "$body" data-viewport) px: $(attr "$body" data-images) images, ${#links[@]} local links, nothing wider than the window"
    else
        fail=1
    fi
done

# 3. A screenshot for people (not a pass/fail criterion).
if [[ ${CHECK_REPORT_SCREENSHOT:-1} != 0 ]]; then
    profile2=$(mktemp -d)
    timeout 120 "$chromium" "${flags[@]/--user-data-dir=$profile/--user-data-dir=$profile2}" \
        --hide-scrollbars --window-size=1400,2400 --screenshot="$out/report.png" "file://$dir/report.html" \
        >/dev/null 2>>"$out/report.chromium.log" || echo "check_report: screenshot failed (ignored)" >&2
    rm -rf "$profile2"
    [[ -f $out/report.png ]] && echo "check_report: screenshot $out/report.png"
fi

if [[ $fail -ne 0 ]]; then
    exit 1
fi
echo "check_report: OK, ${#pages[@]} pages"
