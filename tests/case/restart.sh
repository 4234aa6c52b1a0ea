#!/bin/sh
# A run stopped at a write time and restarted with 'startFrom latestTime' ends in exactly the
# particle state of an uninterrupted run (bitwise, one thread).
# Usage: restart.sh WORKDIR CASE END SPLIT [file:entry=value ...]   (SPLIT: a write time < END)
. "$(dirname "$0")/lib.sh"
WORK=$1
CASE=${2:-singleParticleSedimentation}
END=${3:-0.004}
SPLIT=${4:-0.0025}
shift 4 2>/dev/null || shift $#
# (RESTART_NAME: two tests of one case apart)
a=$(fresh_case "$CASE" "restart_full_${RESTART_NAME:-$CASE}")
b=$(fresh_case "$CASE" "restart_split_${RESTART_NAME:-$CASE}")
for d in "$a" "$b"; do
  setdict "$d" system/sphSchemes parallel/threads 1
  setdict "$d" system/controlDict endTime "$END"
  for e in "$@"; do file=${e%%:*}; rest=${e#*:}; setdict "$d" "$file" "${rest%%=*}" "${rest#*=}"; done
  "$SPHDEM_BIN/sphdemSeed" -case "$d" > /dev/null || fail "seed"
done
"$SPHDEM_BIN/sphdemRun" -case "$a" > "$a/log.sphdemRun" 2>&1 || fail "uninterrupted run"
setdict "$b" system/controlDict endTime "$SPLIT"
"$SPHDEM_BIN/sphdemRun" -case "$b" > "$b/log.1" 2>&1 || fail "first part"
[ -d "$b/$SPLIT" ] || fail "no time directory $SPLIT after the first part"
setdict "$b" system/controlDict endTime "$END"
"$SPHDEM_BIN/sphdemRun" -case "$b" > "$b/log.2" 2>&1 || fail "restart"
grep -q "Start time $SPLIT," "$b/log.2" || fail "the restart did not start from the latest time"
for grp in fluid grains; do
  # (a case without grains has no grain group)
  h5ls "$a/$END/particles.h5/$grp/id" > /dev/null 2>&1 || { [ "$grp" = grains ] && continue; fail "no /$grp in the final file"; }
  for ds in id position velocity density acceleration; do
    [ "$grp" = grains ] && [ "$ds" = density ] && continue
    h5diff "$a/$END/particles.h5" "$b/$END/particles.h5" "/$grp/$ds" "/$grp/$ds" > /dev/null 2>&1 ||
      fail "/$grp/$ds differs between the uninterrupted and the restarted run"
  done
done
echo "restart $CASE: bitwise identical final state at t = $END (fluid and any grains), split at $SPLIT"
# with contacts in the scene, show that they acted
if grep -q contacts "$a/constant/physicsProperties"; then
  /usr/bin/python3 -c "
import h5py, numpy as np, sys
c = h5py.File('$a/$END/particles.h5')['grains/contactForce'][:]
n = int((np.linalg.norm(c, axis=1) > 0).sum())
print('grains in contact at the end:', n)
sys.exit(0 if n >= 2 else 1)" || fail "no contact acted in the contact case"
fi
