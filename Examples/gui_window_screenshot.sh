#!/usr/bin/env bash
# The README's picture of the whole ParaView window (docs/images/gui_window.png): the paraview
# client under Xvfb runs Examples/gui_window_setup.py (the pipeline by the GUI's defaults, FCC
# Iteration's output as RTE Volume), the window is left to paint, then grabbed with
# Examples/x11_grab.py and the client is closed.
#   bash Examples/gui_window_screenshot.sh [--plugin PATH] [--out PNG] [--size WxH]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
plugin="${RTE_PLUGIN:-$here/../build/lib/paraview-5.11/plugins/RadiativeTransfer/RadiativeTransfer.so}"
out="$here/../docs/images/gui_window.png"
size="1280x800"
while [ $# -gt 0 ]; do
  case "$1" in
    --plugin) plugin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --size) size="$2"; shift 2 ;;
    *) echo "gui_window_screenshot.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -f "$plugin" ] || { echo "gui_window_screenshot.sh: plugin not found: $plugin (build first, or --plugin)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export RTE_PLUGIN="$(cd "$(dirname "$plugin")" && pwd)/$(basename "$plugin")" RTE_READY="$work/ready" \
  RTE_OUT="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")" RTE_HERE="$here"
unset PV_PLUGIN_PATH PV_PLUGIN_CONFIG_FILE
# inside the X server: the client in the background, the grab once the script is done and the
# window has had time to paint, then the client is stopped
xvfb-run -a -s "-screen 0 ${size}x24" bash -c '
  paraview --dr --script="$RTE_HERE/gui_window_setup.py" > "$(dirname "$RTE_READY")/client.log" 2>&1 &
  pid=$!
  for i in $(seq 1 600); do [ -f "$RTE_READY" ] && break; kill -0 $pid 2>/dev/null || break; sleep 0.5; done
  if [ ! -f "$RTE_READY" ]; then cat "$(dirname "$RTE_READY")/client.log"; kill $pid 2>/dev/null; exit 1; fi
  sleep 5
  python3 "$RTE_HERE/x11_grab.py" --out "$RTE_OUT"; rc=$?
  kill $pid 2>/dev/null; wait $pid 2>/dev/null
  exit $rc'
