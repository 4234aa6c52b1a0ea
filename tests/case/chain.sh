#!/bin/sh
# The seed -> run -> post -> compare chain of a case (its Allrun), on a copy in WORKDIR, with
# optional dictionary edits "file:entry=value" making a small version of it. With --expect-pass
# every comparison of the case must PASS; otherwise the chain must complete and report.
# Usage: chain.sh WORKDIR CASE [--expect-pass] [file:entry=value ...]
. "$(dirname "$0")/lib.sh"
WORK=$1
CASE=$2
shift 2
expect_pass=0
d=$(fresh_case "$CASE" "chain_${CHAIN_NAME:-$CASE}")  # (CHAIN_NAME: two tests of one case apart)
for a in "$@"; do
  if [ "$a" = --expect-pass ]; then expect_pass=1; continue; fi
  file=${a%%:*}; rest=${a#*:}; entry=${rest%%=*}; value=${rest#*=}
  setdict "$d" "$file" "$entry" "$value"
done
if [ $expect_pass -eq 1 ]; then
  "$d/Allrun" || fail "$CASE: Allrun failed"
else
  # comparisons may fail on a reduced case; the chain itself must not
  sed -i 's/^runApplication sphdemPost$/runApplication sphdemPost -noCheck/' "$d/Allrun"
  "$d/Allrun" || fail "$CASE: Allrun failed"
fi
# the case's own results, or those of the cases of a sweep below it (sweep/<point>/)
summaries=$(ls "$d"/postProcessing/*/*/summary.txt "$d"/sweep/*/postProcessing/*/*/summary.txt 2>/dev/null)
[ -n "$(ls "$d"/postProcessing/*/*/*.csv "$d"/sweep/*/postProcessing/*/*/*.csv 2>/dev/null)" ] || fail "$CASE: no function-object output"
ls "$d"/*.png > /dev/null 2>&1 || fail "$CASE: no plot"
[ -n "$summaries" ] || fail "$CASE: no comparison with theory was reported"
n=$(cat $summaries | grep -c -E "PASS|FAIL")
[ "$n" -gt 0 ] || fail "$CASE: no comparison with theory was reported"
if [ $expect_pass -eq 1 ] && grep -q FAIL $summaries; then fail "$CASE: a comparison failed"; fi
# optional range checks on a table the case wrote: CHAIN_CHECK="file column min max" (one check)
if [ -n "${CHAIN_CHECK:-}" ]; then
  set -- $CHAIN_CHECK
  [ -f "$d/$1" ] || fail "$CASE: no $1"
  /usr/bin/python3 - "$d/$1" "$2" "$3" "$4" <<'PY' || fail "$CASE: $2 in $1 outside [$3, $4]"
import csv, sys
path, col, lo, hi = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
rows = list(csv.DictReader(open(path)))
bad = [r for r in rows if not lo <= float(r[col]) <= hi]
for r in rows:
    print(f"{path}: {col} = {float(r[col]):.4g} (accepted {lo:g} .. {hi:g}) for {r}")
sys.exit(1 if bad or not rows else 0)
PY
fi
echo "chain $CASE: complete"
