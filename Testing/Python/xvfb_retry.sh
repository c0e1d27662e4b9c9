#!/usr/bin/env bash
# Run a command under `xvfb-run -a`, up to twice more (5 s apart) if the X server itself failed
# (Xvfb not accepting the connection, or the window could not be created): seen in this
# project's CI clone runs on a loaded machine, in a test that passes on its own, once twice in a
# row. Each retry is printed; a failure of the test itself (any other exit) is not retried.
#   xvfb_retry.sh XVFB_RUN COMMAND [ARGS...]
set -u
xvfb=$1
shift
log=$(mktemp)
for attempt in 1 2 3; do
  "$xvfb" -a "$@" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  if [ "$rc" -eq 0 ] || ! grep -qE "bad X server connection|CreateAWindow|cannot open display|Xvfb failed to start" "$log"; then
    rm -f "$log"
    exit "$rc"
  fi
  [ "$attempt" -lt 3 ] && echo "xvfb_retry.sh: the X server failed (exit $rc): retrying in 5 s" && sleep 5
done
rm -f "$log"
exit "$rc"
