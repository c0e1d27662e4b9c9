"""What the filters write and read (issue 17: the fluence-only option, array conversion):

- FCCIteration's OutputRadiance off leaves MediaRadiance and Source out of the output and
  changes no fluence value (compared exactly with the same run with it on); the field data
  RadianceOmitted says so; RTE Volume Render then fails naming OutputRadiance, and renders the
  direct term with IncludeMediaTerm off.
- The input arrays are converted through vtkArrayDispatch whatever their type: an extinction
  array given as double, as float and as 32-bit int (integral values) gives the same solution
  (exactly, since every value is exactly representable in float).
- The output arrays keep their type between runs (float32 at ordinary units), also when the
  light power changes by 1e6 (the type depends on the unit scale, not on the values).
"""
import numpy as np
from paraview.simple import *  # noqa: F401,F403
from vtkmodules.util.numpy_support import vtk_to_numpy
import rtetest

args = rtetest.parse_args()
rtetest.load_plugin(args.plugin, globals())
captured = rtetest.run_captured


scene = RTEScene(Scene="Cloud", Dimensions=[24, 24, 12])
init = RTEInitialApproximation(Input=scene, ExtinctionArray=["POINTS", "Extinction"],
                               LightPosition=[12.0, -6.0, 8.0], LightPower=50.0)
full = RTEFCCIteration(Input=init, NumberOfIterations=60, Tolerance=1e-6)
lean = RTEFCCIteration(Input=init, NumberOfIterations=60, Tolerance=1e-6, OutputRadiance=0)
a = rtetest.fetch(full)
b = rtetest.fetch(lean)
names = lambda d: sorted(d.GetPointData().GetArrayName(i) for i in range(d.GetPointData().GetNumberOfArrays()))
rtetest.check("MediaRadiance" in names(a) and "Source" in names(a),
              "OutputRadiance on: the 12-direction arrays are in the output", names(a),
              "MediaRadiance and Source")
rtetest.check("MediaRadiance" not in names(b) and "Source" not in names(b),
              "OutputRadiance off: MediaRadiance and Source left out", names(b), "neither")
rtetest.check(rtetest.field_value(b, "RadianceOmitted") == 1 and rtetest.field_value(a, "RadianceOmitted") == 0,
              "field data RadianceOmitted", (rtetest.field_value(a, "RadianceOmitted"),
                                            rtetest.field_value(b, "RadianceOmitted")), "(0, 1)")
for name in ("TotalFluence", "MediaFluence", "DirectFluence"):
    fa = rtetest.point_array(a, name)
    fb = rtetest.point_array(b, name)
    diff = float(np.max(np.abs(fa - fb)))
    rtetest.check(diff == 0.0 and fa.size == 24 * 24 * 12, "%s identical with OutputRadiance off" % name,
                  diff, 0)
ra = a.GetPointData().GetArray("MediaRadiance")
saved = ra.GetNumberOfTuples() * ra.GetNumberOfComponents() * ra.GetDataTypeSize()
rtetest.check(saved == 48 * 24 * 24 * 12, "memory of the array left out (bytes per point)",
              saved / (24 * 24 * 12), 48)

render, text = captured(lambda: (lambda r: (r.UpdatePipeline(), r)[1])(
    RTEVolumeRender(Input=lean, ImageResolution=[40, 30])))
rtetest.check("OutputRadiance" in text and render.GetDataInformation().GetNumberOfPoints() == 0,
              "VolumeRender on a fluence-only input fails naming OutputRadiance",
              next((l.strip()[:200] for l in text.splitlines() if "OutputRadiance" in l), "(no such message)"),
              "names OutputRadiance")
direct_only = RTEVolumeRender(Input=lean, ImageResolution=[40, 30], IncludeMediaTerm=0)
img = rtetest.fetch(direct_only)
rtetest.check(img.GetNumberOfPoints() == 1200, "VolumeRender with IncludeMediaTerm off renders it",
              img.GetNumberOfPoints(), 1200)

# input arrays of other types, through the dispatch
solutions = {}
for kind in ("Double", "Float", "Int"):
    # integral extinction values (0..3 /unit) so that every type holds them exactly
    calc = Calculator(Input=scene, ResultArrayName="ExtinctionTyped", ResultArrayType=kind,
                      Function="floor(Extinction*2)")
    i2 = RTEInitialApproximation(Input=calc, ExtinctionArray=["POINTS", "ExtinctionTyped"],
                                 LightPosition=[12.0, -6.0, 8.0], LightPower=50.0)
    f2 = RTEFCCIteration(Input=i2, NumberOfIterations=20, Tolerance=0.0)
    d = rtetest.fetch(f2)
    typed = rtetest.fetch(calc).GetPointData().GetArray("ExtinctionTyped")
    solutions[kind] = (typed.GetDataTypeAsString(), rtetest.point_array(d, "TotalFluence"))
types = {k: v[0] for k, v in solutions.items()}
rtetest.check(types == {"Double": "double", "Float": "float", "Int": "int"},
              "the extinction arrays have the three types", types, "double, float, int")
for kind in ("Double", "Int"):
    diff = float(np.max(np.abs(solutions[kind][1] - solutions["Float"][1])))
    rtetest.check(diff == 0.0 and np.max(solutions["Float"][1]) > 0,
                  "a %s extinction array gives the float one's solution" % kind.lower(), diff, 0)

# output array types do not depend on the values
types_before = {n: a.GetPointData().GetArray(n).GetDataTypeAsString() for n in ("TotalFluence", "MediaRadiance", "MediaFluence")}
init.LightPower = 5.0e7
c = rtetest.fetch(full)
types_after = {n: c.GetPointData().GetArray(n).GetDataTypeAsString() for n in ("TotalFluence", "MediaRadiance", "MediaFluence")}
ratio = float(np.max(rtetest.point_array(c, "TotalFluence")) / np.max(rtetest.point_array(a, "TotalFluence")))
rtetest.check(types_before == types_after and set(types_after.values()) == {"float"},
              "output array types unchanged by a 1e6 brighter light", (types_before, types_after, "peak ratio %.3g" % ratio),
              "float, unchanged")

# InitialApproximation's OpticalDepthMethod through the filter (the method's error itself is
# Kernels.OpticalDepth's): the field data names what ran; Auto takes Propagated only where the
# accuracy asked for allows it (a ray-march step of at least one grid step, the Draft preset's);
# OpenCL's propagation gives the CPU backend's.
def depth_run(**kw):
    proxy = RTEInitialApproximation(scene, ExtinctionArray=["POINTS", "Extinction"],
                                    LightPosition=[12.0, -6.0, 8.0], LightPower=50.0, Backend="CPU", **kw)
    (_, text) = captured(lambda: proxy.UpdatePipeline())
    return rtetest.fetch(proxy), text

exact, _ = depth_run(OpticalDepthMethod="Exact")
propagated, _ = depth_run(OpticalDepthMethod="Propagated")
auto_default, _ = depth_run()
auto_step1, _ = depth_run(RayMarchStep=1.0)
methods = tuple(rtetest.field_value(d, "OpticalDepthMethod") for d in (exact, propagated, auto_default, auto_step1))
rtetest.check(methods == ("Exact", "Propagated", "Exact", "Propagated"),
              "field data OpticalDepthMethod: Exact, Propagated, Auto at step 0.5, Auto at step 1", methods,
              ("Exact", "Propagated", "Exact", "Propagated"))
fe = rtetest.point_array(exact, "DirectFluence")
fp = rtetest.point_array(propagated, "DirectFluence")
direct_l2 = float(np.linalg.norm(fp - fe) / np.linalg.norm(fe))
# measured 2026-12-18 (VM): see the print; the bound is Kernels.OpticalDepth's for the cloud
rtetest.check(0.0 < direct_l2 <= 1.25e-2, "Propagated against Exact through the filter: DirectFluence relative L2",
              "%.2e" % direct_l2, "(0, 1.25e-2]")
on_opencl = RTEInitialApproximation(scene, ExtinctionArray=["POINTS", "Extinction"], LightPosition=[12.0, -6.0, 8.0],
                                    LightPower=50.0, Backend="OpenCL", OpticalDepthMethod="Propagated")
on_opencl.UpdatePipeline()
d = rtetest.fetch(on_opencl)
if str(rtetest.field_value(d, "InitialApproximationBackend")).startswith("OpenCL"):
    fo = rtetest.point_array(d, "DirectFluence")
    across = float(np.linalg.norm(fo - fp) / np.linalg.norm(fp))
    rtetest.check(rtetest.field_value(d, "OpticalDepthMethod") == "Propagated" and across <= 1e-5,
                  "Propagated on OpenCL: the field data, and DirectFluence against the CPU backend's (relative L2)",
                  (rtetest.field_value(d, "OpticalDepthMethod"), "%.2e" % across), ("Propagated", "<= 1e-5"))
else:
    print("skip: OpenCL is not available here (Propagated on a GPU backend not checked)")

# InitialApproximation's TransportCorrection through the filters (whether the corrected solve is
# right is Reference.MCXScenes' question, against Monte Carlo): Auto corrects g 0.9 and leaves g 0.6;
# the output keeps the medium as given in Medium* (the render's) and the corrected one in
# Transport*; FCCIteration iterates the corrected medium: its fluence equals, to rounding, that of
# the same corrected medium given directly with the correction off.
def transport_run(g, **kw):
    cube = RTEScene(Scene="Homogeneous cube", Dimensions=[16, 16, 16], HomogeneousExtinction=1.5,
                    HomogeneousAlbedo=0.95, HomogeneousAnisotropy=g)
    ia = RTEInitialApproximation(cube, ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1,
                                 AlbedoArray=["POINTS", "Albedo"], UseAnisotropyArray=1,
                                 AnisotropyArray=["POINTS", "Anisotropy"], LightPower=10.0, Backend="CPU", **kw)
    it = RTEFCCIteration(Input=ia, NumberOfIterations=400, Tolerance=1e-7, Backend="CPU")
    return rtetest.fetch(ia), rtetest.fetch(it)

ia09, it09 = transport_run(0.9)
ia06, _ = transport_run(0.6)
ia09off, _ = transport_run(0.9, TransportCorrection="Off")
ia06on, _ = transport_run(0.6, TransportCorrection="On")
flags = tuple(int(rtetest.field_value(d, "TransportCorrection")) for d in (ia09, ia06, ia09off, ia06on))
rtetest.check(flags == (1, 0, 0, 1), "field data TransportCorrection: Auto at g 0.9, Auto at g 0.6, Off at 0.9, On at 0.6",
              flags, (1, 0, 0, 1))
pd = ia09.GetPointData()
has = tuple(pd.GetArray(n) is not None for n in ("TransportExtinction", "TransportAlbedo"))
st_real = rtetest.point_array(ia09, "MediumExtinction")
g_real = rtetest.point_array(ia09, "MediumAnisotropy")
st_tr = rtetest.point_array(ia09, "TransportExtinction") if all(has) else np.zeros(1)
a_tr = rtetest.point_array(ia09, "TransportAlbedo") if all(has) else np.zeros(1)
inside = st_real > 0
expect_st = 1.5 * (1 - 0.95 * 0.9)
expect_a = 0.95 * (1 - 0.9) / (1 - 0.95 * 0.9)
worst = max(float(np.max(np.abs(st_tr[inside] - expect_st))) / expect_st if all(has) else 1.0,
            float(np.max(np.abs(a_tr[inside] - expect_a))) / expect_a if all(has) else 1.0)
rtetest.check(all(has) and np.allclose(st_real[inside], 1.5) and np.allclose(g_real[inside], 0.9) and worst <= 1e-6,
              "g 0.9: Medium* as given (sigma_t 1.5, g 0.9), Transport* the corrected medium (sigma_t %.4f, "
              "albedo %.4f; worst relative difference)" % (expect_st, expect_a),
              (has, "%.1e" % worst), "both arrays, <= 1e-6")
rtetest.check(ia06.GetPointData().GetArray("TransportExtinction") is None,
              "g 0.6 under Auto: no Transport* arrays", ia06.GetPointData().GetArray("TransportExtinction") is None, True)
# the same corrected medium given directly (g 0, correction off): the same fluence
cube_c = RTEScene(Scene="Homogeneous cube", Dimensions=[16, 16, 16], HomogeneousExtinction=expect_st,
                  HomogeneousAlbedo=expect_a, HomogeneousAnisotropy=0.0)
ia_c = RTEInitialApproximation(cube_c, ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1,
                               AlbedoArray=["POINTS", "Albedo"], UseAnisotropyArray=1,
                               AnisotropyArray=["POINTS", "Anisotropy"], LightPower=10.0, Backend="CPU",
                               TransportCorrection="Off")
it_c = rtetest.fetch(RTEFCCIteration(Input=ia_c, NumberOfIterations=400, Tolerance=1e-7, Backend="CPU"))
f1 = rtetest.point_array(it09, "TotalFluence")
f2 = rtetest.point_array(it_c, "TotalFluence")
same = float(np.linalg.norm(f1 - f2) / np.linalg.norm(f2))
rtetest.check(same <= 1e-5, "g 0.9 corrected against its corrected medium given directly: TotalFluence relative L2",
              "%.2e" % same, "<= 1e-5")

# Near-light scattering through the filters (whether it is right is Kernels.NearLight's and
# Reference.MCXScenes' question): NearLightCells 0 (default) with a light on a lattice point makes
# one virtual light, writes NearLightFluence (non-negative, largest next to the light), and
# FCCIteration's MediaFluence is its lattice part plus that array; -1 writes none; both conserve
# energy alike (absorbed power, direct + media, within 2 % of each other).
def near_run(cells):
    cube = RTEScene(Scene="Homogeneous cube", Dimensions=[16, 16, 16], HomogeneousExtinction=1.5,
                    HomogeneousAlbedo=0.8, HomogeneousAnisotropy=0.0)
    ia = RTEInitialApproximation(cube, ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1,
                                 AlbedoArray=["POINTS", "Albedo"], LightPosition=[8.0, 8.0, 8.0],
                                 LightPower=10.0, Backend="CPU", NearLightCells=cells)
    it = RTEFCCIteration(Input=ia, NumberOfIterations=400, Tolerance=1e-7, Backend="CPU")
    return rtetest.fetch(ia), rtetest.fetch(it)

ia_on, it_on = near_run(0)
ia_off, it_off = near_run(-1)
virtual = (int(rtetest.field_value(ia_on, "NearLightVirtualLights")), int(rtetest.field_value(ia_off, "NearLightVirtualLights")))
arrays = (ia_on.GetPointData().GetArray("NearLightFluence") is not None,
          ia_off.GetPointData().GetArray("NearLightFluence") is not None)
rtetest.check(virtual == (1, 0) and arrays == (True, False),
              "NearLightCells 0 / -1: field data NearLightVirtualLights and the NearLightFluence array",
              (virtual, arrays), ((1, 0), (True, False)))
if arrays[0]:
    near = rtetest.point_array(ia_on, "NearLightFluence")
    centre = (8 * 16 + 8) * 16 + 8
    rtetest.check(near.min() >= 0.0 and int(np.argmax(near)) == centre,
                  "NearLightFluence non-negative, largest at the light", ("%.3g" % near.min(), int(np.argmax(near))),
                  (">= 0", centre))
    # FCCIteration's MediaFluence includes it: what is left is the lattice's own media fluence
    media = rtetest.point_array(it_on, "MediaFluence")
    rest = media - near
    rtetest.check(float(np.min(rest)) >= -1e-6 * float(media.max()) and
                  float(np.linalg.norm(rest)) < float(np.linalg.norm(media)),
                  "MediaFluence = the lattice's media fluence + NearLightFluence (the rest non-negative and smaller)",
                  "%.3g" % float(np.min(rest)), ">= 0")
ab = [rtetest.field_value(d, "DirectAbsorbedPower") + rtetest.field_value(d, "MediaAbsorbedPower") for d in (it_on, it_off)]
rtetest.check(abs(ab[0] / ab[1] - 1) <= 0.02, "absorbed power (direct + media) with and without near-light scattering",
              "%.4f / %.4f" % (ab[0], ab[1]), "within 2 %")

rtetest.finish()
