#!/usr/bin/env bash
# Install test (ctest: Plugin.Install): `cmake --install` the build into a temporary prefix,
# then pvbatch finds the installed plugin through PV_PLUGIN_PATH alone (no LoadPlugin) and
# runs RTE Scene -> RTE Initial Approximation on it.
#
#   install_test.sh --build BUILD_DIR [--work DIR] [--cmake EXE] [--pvbatch EXE]
#
# Checks: the plugin lands in PREFIX/lib*/paraview-5.11/plugins/RadiativeTransfer/ and does not
# resolve libraries from the build tree; without PV_PLUGIN_PATH pvbatch does NOT know RTEScene
# (so the positive check cannot pass by accident); with PV_PLUGIN_PATH set to the installed
# plugin's folder pvbatch loads it from the prefix, and the Initial Approximation's output has
# the point array DirectFluence, finite, non-negative and not all zero. The prefix is removed
# afterwards (kept with RTE_KEEP_INSTALL=1). The installed plain-VTK package rtevtk (when built)
# must import and run from the prefix alone.
set -u

build=""
work="."
cmake_exe="cmake"
pvbatch="pvbatch"
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --cmake) cmake_exe="$2"; shift 2 ;;
    --pvbatch) pvbatch="$2"; shift 2 ;;
    *) echo "install_test.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done

fail() { echo "Plugin.Install FAILED: $*"; exit 1; }

if [ -z "$build" ] || [ ! -f "$build/CMakeCache.txt" ]; then fail "not a build directory: --build '$build'"; fi
build="$(cd "$build" && pwd)"
mkdir -p "$work" || fail "cannot create $work"
prefix="$(mktemp -d "$(cd "$work" && pwd)/install.XXXXXX")" || fail "mktemp failed"
if [ "${RTE_KEEP_INSTALL:-0}" != 1 ]; then
  trap 'rm -rf "$prefix"' EXIT
fi

echo "== $cmake_exe --install $build --prefix $prefix"
"$cmake_exe" --install "$build" --prefix "$prefix" || fail "cmake --install failed"

mapfile -t found < <(find "$prefix" -name RadiativeTransfer.so -type f)
[ ${#found[@]} -eq 1 ] || fail "expected one RadiativeTransfer.so under $prefix, found ${#found[@]}: ${found[*]:-}"
so="${found[0]}"
plugin_dir="$(dirname "$so")"
echo "installed plugin: $so"
case "$plugin_dir" in
  "$prefix"/lib*/paraview-5.11/plugins/RadiativeTransfer) ;;
  *) fail "plugin installed in an unexpected place: $plugin_dir" ;;
esac

# the installed plugin must not depend on the build tree (the prefix may lie inside it)
if ldd "$so" | grep -F "=> $build/" | grep -vF "=> $prefix/"; then
  fail "the installed plugin resolves libraries from the build tree (above)"
fi
if ldd "$so" | grep -F "not found"; then
  fail "the installed plugin has unresolved libraries (above)"
fi

snippet="$prefix/check_plugin_path.py"
cat > "$snippet" <<'EOF'
# No LoadPlugin: the plugin must come from PV_PLUGIN_PATH (or, in mode "absent", not at all).
import math
import os
import sys

import paraview.simple as simple
from paraview import servermanager
from vtkmodules.util.numpy_support import vtk_to_numpy

mode = sys.argv[1]
has = all(hasattr(simple, f) for f in ("RTEScene", "RTEInitialApproximation"))
if mode == "absent":
    if has:
        sys.exit("RTEScene is defined without PV_PLUGIN_PATH: something else loads the plugin")
    print("ok   without PV_PLUGIN_PATH the RTE filters are not defined")
    sys.exit(0)

if not has:
    sys.exit("FAIL RTEScene / RTEInitialApproximation not defined: the plugin was not loaded "
             "from PV_PLUGIN_PATH=%s" % os.environ.get("PV_PLUGIN_PATH"))
# where did it come from?
from paraview.modules.vtkRemotingCore import vtkPVPluginTracker
tracker = vtkPVPluginTracker.GetInstance()
files = [tracker.GetPluginFileName(i) for i in range(tracker.GetNumberOfPlugins())
         if tracker.GetPluginName(i) == "RadiativeTransfer" and tracker.GetPluginLoaded(i)]
expected = os.path.realpath(os.environ["RTE_EXPECTED_PLUGIN"])
if not any(os.path.realpath(f) == expected for f in files):
    sys.exit("FAIL plugin loaded from %s, expected %s" % (files, expected))
print("ok   plugin loaded from %s" % files)

scene = simple.RTEScene(Scene="Cloud", Dimensions=[24, 24, 12])
scene.UpdatePipeline()
init = simple.RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                                      UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
                                      LightPosition=[12.0, -6.0, 8.0], LightPower=50.0)
init.UpdatePipeline()
data = servermanager.Fetch(init)
n = data.GetNumberOfPoints()
if n != 24 * 24 * 12:
    sys.exit("FAIL output has %d points, expected %d" % (n, 24 * 24 * 12))
arr = data.GetPointData().GetArray("DirectFluence")
if arr is None:
    names = [data.GetPointData().GetArrayName(i) for i in range(data.GetPointData().GetNumberOfArrays())]
    sys.exit("FAIL point array DirectFluence missing; arrays: %s" % names)
v = vtk_to_numpy(arr)
if not (v.size == n and all(math.isfinite(x) for x in (v.min(), v.max())) and v.min() >= 0 and v.max() > 0):
    sys.exit("FAIL DirectFluence not finite/non-negative/non-zero: min %g max %g" % (v.min(), v.max()))
print("ok   DirectFluence present: %d values, min %.4g, max %.4g" % (v.size, v.min(), v.max()))
print("PASS")
EOF

# clean environment: nothing else may provide the plugin
unset RTE_PLUGIN PV_PLUGIN_CONFIG_FILE
echo "== pvbatch without PV_PLUGIN_PATH (the filters must be unknown)"
env -u PV_PLUGIN_PATH "$pvbatch" "$snippet" absent || fail "negative check failed"

echo "== PV_PLUGIN_PATH=$plugin_dir pvbatch (no LoadPlugin)"
out="$(PV_PLUGIN_PATH="$plugin_dir" RTE_EXPECTED_PLUGIN="$so" "$pvbatch" "$snippet" present 2>&1)"
rc=$?
echo "$out"
[ $rc -eq 0 ] || fail "pvbatch exited with $rc"
echo "$out" | grep -qx "PASS" || fail "the snippet did not report PASS"

# the plain-VTK Python package (built by default): importable from the prefix alone, with
# Debian's python3 and no LD_LIBRARY_PATH
pydir="$(find "$prefix" -type d -name rte-python | head -1)"
if [ -n "$pydir" ]; then
  echo "== /usr/bin/python3 with PYTHONPATH=$pydir (plain VTK, the installed package)"
  PYTHONPATH="$pydir" env -u LD_LIBRARY_PATH /usr/bin/python3 -c "
from rtevtk.RadiativeTransferFilters import vtkRTESceneSource
s = vtkRTESceneSource(); s.SetDimensions(6, 5, 4); s.Update()
n = s.GetOutput().GetNumberOfPoints()
assert n == 120, n
print('ok   installed rtevtk package runs RTE Scene: %d points' % n)" || fail "the installed rtevtk package does not import or run"
fi
echo "Plugin.Install passed"
