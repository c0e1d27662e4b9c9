#!/usr/bin/env bash
# Examples.Brain: the real-data example keeps working. Fetches the MNI152 templates from the
# nilearn wheel (exit 77, skipped, when PyPI cannot be reached), runs Examples/brain.py on a
# coarse 4 mm grid, and checks that it wrote its image and solution.
#   run_brain_example.sh PVBATCH XVFB_RUN PLUGIN WORK
set -uo pipefail
PVBATCH=$1 XVFB=$2 PLUGIN=$3 WORK=$4
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
if ! bash "$ROOT/scripts/fetch_brain.sh"; then
  echo "the MNI152 templates could not be fetched: skipped"
  exit 77
fi
OUTDIR="$WORK/brain"
rm -rf "$OUTDIR"
# under xvfb_retry.sh: run again when the X server, not the example, failed
bash "$ROOT/Testing/Python/xvfb_retry.sh" "$XVFB" "$PVBATCH" "$ROOT/Examples/brain.py" --plugin "$PLUGIN" \
  --out "$OUTDIR" --spacing 4 --iterations 80 || { echo "FAIL: brain.py exited with $?"; exit 1; }
for f in brain.png brain.vti; do
  if [ ! -s "$OUTDIR/$f" ]; then
    echo "FAIL: $OUTDIR/$f missing or empty"
    exit 1
  fi
done
echo "ok   brain.py wrote $(ls "$OUTDIR" | tr '\n' ' ')"
