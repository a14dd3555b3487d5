#!/bin/sh
# Verifies headtrackd.service with systemd-analyze: `verify` (syntax, directives, ExecStart=)
# and `security --offline=true` against a maximum exposure score.
# usage: verify_unit.sh UNIT BUILT_HEADTRACKD MAX_EXPOSURE     (exit 77 = skipped)
set -eu
unit=$1 built=$2 max=$3
analyze=$(command -v systemd-analyze || true)
if [ -z "$analyze" ]; then
  echo "SKIP: systemd-analyze not installed"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# verify insists that ExecStart='s binary exists; the installed path (/usr/bin/headtrackd) does
# not on a build machine. Use the built daemon, or /bin/true if it was not built: the unit's
# directives are what is under test, not the binary.
exe=/bin/true
[ -n "$built" ] && [ -x "$built" ] && exe=$built
echo "ExecStart binary for verification: $exe"
sed "s|^ExecStart=[^ ]*|ExecStart=$exe|" "$unit" > "$work/headtrackd.service"
# --man=no: verify would otherwise run man(1) for Documentation= entries.
"$analyze" verify --man=no "$work/headtrackd.service"
echo "systemd-analyze verify: ok"
# --threshold (0..100, i.e. exposure x 10) makes security exit non-zero above it.
threshold=$(awk -v m="$max" 'BEGIN { printf "%d", m * 10 + 0.5 }')
"$analyze" security --offline=true --threshold="$threshold" "$work/headtrackd.service" > "$work/security.txt" 2>&1 || {
  cat "$work/security.txt"
  echo "FAIL: exposure above $max"
  exit 1
}
grep "Overall exposure level" "$work/security.txt"
echo "threshold: $max"
