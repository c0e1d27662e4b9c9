"""Input conventions: cell arrays put the lattice on the cell centres (checked against the pure
absorber's closed form there), several lights superpose (the solution for two lights is the sum
of the two single-light solutions; the problem is linear), DensityScale multiplies the
extinction array, and the defaults come from the input's data once it has been updated (as the
GUI's Apply does): the arrays named Extinction, Albedo, Anisotropy selected and used, the main
light at the input's SuggestedLightPosition with its SuggestedLightPower; without them, the
bounds' centre and the XML defaults."""
import numpy as np
from paraview.simple import *  # noqa: F401,F403
import rtetest

args = rtetest.parse_args()
rtetest.load_plugin(args.plugin, globals())

# --- cell data: a pure absorber on the cell centres of a 32^3-point image (31^3 cells)
n, sigma = 32, 0.1
scene = RTEScene(Scene="Homogeneous cube", Dimensions=[n, n, n], HomogeneousExtinction=sigma)
cells = PointDatatoCellData(Input=scene)
light = [15.5, 15.5, 15.5]  # the centre of the middle cell (15, 15, 15)
init = RTEInitialApproximation(Input=cells, ExtinctionArray=["CELLS", "Extinction"], Albedo=0.0,
                               LightPosition=light, LightPower=1.0)
out = rtetest.fetch(init)
arr = out.GetCellData().GetArray("TotalFluence")
rtetest.check(arr is not None and out.GetPointData().GetArray("TotalFluence") is None,
              "cell input gives cell outputs", "cell array present" if arr is not None else "missing", "cell array")
total = rtetest.vtk_to_numpy(arr).astype(float)
m = n - 1
k, j, i = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
x, y, z = (i + 0.5).ravel(), (j + 0.5).ravel(), (k + 0.5).ravel()
r = np.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + (z - light[2]) ** 2)
mask = r >= 2
exact = np.exp(-sigma * r[mask]) / (4 * np.pi * r[mask] ** 2)
err = np.max(np.abs(total[mask] - exact) / exact)
rtetest.check(err < 0.01, "cell-centred absorber vs closed form", "%.2e" % err, "1e-2")

# --- superposition of two lights in a scattering, heterogeneous medium
cloud = RTEScene(Scene="Cloud", Dimensions=[24, 24, 16])
common = dict(ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1, AlbedoArray=["POINTS", "Albedo"],
              UseAnisotropyArray=1, AnisotropyArray=["POINTS", "Anisotropy"])
a = RTEInitialApproximation(Input=cloud, LightPosition=[6.0, 8.0, 7.0], LightPower=2.0, **common)
b = RTEInitialApproximation(Input=cloud, LightPosition=[17.0, 15.0, 9.0], LightPower=0.5, **common)
ab = RTEInitialApproximation(Input=cloud, LightPosition=[6.0, 8.0, 7.0], LightPower=2.0,
                             AdditionalLights=[17.0, 15.0, 9.0, 0.5], **common)
res = {}
for name, src in (("a", a), ("b", b), ("ab", ab)):
    f = RTEFCCIteration(Input=src, NumberOfIterations=60, Tolerance=0.0)
    res[name] = rtetest.point_array(rtetest.fetch(f), "TotalFluence")
dev = np.linalg.norm(res["ab"] - res["a"] - res["b"]) / np.linalg.norm(res["ab"])
rtetest.check(dev < 1e-5, "two lights = sum of single lights (L2, after 60 iterations)", "%.2e" % dev, "1e-5")
lights = rtetest.fetch(ab).GetFieldData().GetArray("LightPositions")
rtetest.check(lights.GetNumberOfTuples() == 2, "both lights recorded in field data", lights.GetNumberOfTuples(), 2)

# --- DensityScale
s1 = RTEInitialApproximation(Input=cloud, DensityScale=2.0, LightPosition=[6.0, 8.0, 7.0], **common)
d1 = rtetest.point_array(rtetest.fetch(s1), "MediumExtinction")
d0 = rtetest.point_array(rtetest.fetch(cloud), "Extinction")
rtetest.check(np.allclose(d1, 2.0 * d0, rtol=1e-6), "DensityScale multiplies the extinction",
              "max rel dev %.1e" % (np.max(np.abs(d1 - 2 * d0)) / d0.max()), "1e-6")
# --- defaults from the data (the three domains of Plugin/ServerManager)
scene = RTEScene(Scene="Cloud", Dimensions=[24, 20, 16])
scene.UpdatePipeline()  # what the GUI's Apply does before the next filter is made
fd = rtetest.fetch(scene).GetFieldData()
suggested = list(fd.GetArray("SuggestedLightPosition").GetTuple3(0))
power = fd.GetArray("SuggestedLightPower").GetValue(0)
init = RTEInitialApproximation(Input=scene)
got = (list(init.ExtinctionArray), int(init.UseAlbedoArray), list(init.AlbedoArray),
       int(init.UseAnisotropyArray), list(init.AnisotropyArray))
want = (["POINTS", "Extinction"], 1, ["POINTS", "Albedo"], 1, ["POINTS", "Anisotropy"])
rtetest.check(got == want, "defaults from the data: the named arrays, selected and used", got, want)
rtetest.check(np.allclose(list(init.LightPosition), suggested) and abs(init.LightPower - power) <= 1e-12 * power,
              "defaults from the data: the main light at SuggestedLightPosition, SuggestedLightPower",
              (list(init.LightPosition), init.LightPower), (suggested, power))
Delete(init)
# a constant set beside the array the default turned on is not used: a warning says so
def make_with_constant():
    p = RTEInitialApproximation(Input=scene, Albedo=0.5)
    p.UpdatePipeline()
    return p
init, text = rtetest.run_captured(make_with_constant)
rtetest.check(int(init.UseAlbedoArray) == 1 and "Albedo is 0.5 but UseAlbedoArray is on" in text,
              "Albedo set beside the default-on AlbedoArray: warned that the constant is not used",
              (int(init.UseAlbedoArray), "warned" if "Albedo is 0.5 but UseAlbedoArray is on" in text else "silent"),
              (1, "warned"))
Delete(init)
# an input without those: Extinction by name only, the constants, the light at the centre
cube = RTEScene(Scene="Homogeneous cube", Dimensions=[10, 12, 14])
plain = PassArrays(Input=cube, PointDataArrays=["Extinction"])
plain.UpdatePipeline()
init = RTEInitialApproximation(Input=plain)
got = (list(init.ExtinctionArray), int(init.UseAlbedoArray), int(init.UseAnisotropyArray),
       list(init.LightPosition), init.LightPower)
want = (["POINTS", "Extinction"], 0, 0, [4.5, 5.5, 6.5], 1.0)
rtetest.check(got == want, "defaults without albedo, anisotropy and suggestions: constants, the centre",
              got, want)
rtetest.finish()
