"""The optical depth the renderer interpolates from the lattice against an exact march, on the
sphere_g0 image scene (docs/accuracy/mitsuba_trials.txt, item 2). Run with pvbatch:

  pvbatch Examples/analysis/tau_interpolation_check.py build/lib/paraview-5.11/plugins/RadiativeTransfer/RadiativeTransfer.so
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "Testing", "Reference"))
import image_scenes as isc  # noqa: E402
from paraview.simple import *  # noqa: F401,F403
from paraview import servermanager
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
LoadPlugin(sys.argv[1], remote=False, ns=globals())
s = isc.scene("sphere_g0")
st = s["sigma_t"]; nz, ny, nx = st.shape
img = vtkImageData(); img.SetDimensions(nx, ny, nz)
for name, key in (("Extinction","sigma_t"),):
    a = numpy_to_vtk(st.ravel(), deep=1); a.SetName(name); img.GetPointData().AddArray(a)
src = TrivialProducer(); src.GetClientSideObject().SetOutput(img)
init = RTEInitialApproximation(Input=src, ExtinctionArray=["POINTS","Extinction"], Albedo=0.9, LightPosition=list(s["light"]), LightPower=2000.0)
out = servermanager.Fetch(init)
tau = vtk_to_numpy(out.GetPointData().GetArray("OpticalDepth")).reshape(nz, ny, nx)
def tri(f, p):
    u = np.clip(p, 0, np.array([nx-1, ny-1, nz-1]) - 1e-6)
    i = np.floor(u).astype(int); t = u - i
    v = 0
    for dx in (0,1):
        for dy in (0,1):
            for dz in (0,1):
                w = (t[:,0] if dx else 1-t[:,0])*(t[:,1] if dy else 1-t[:,1])*(t[:,2] if dz else 1-t[:,2])
                v = v + w*f[i[:,2]+dz, i[:,1]+dy, i[:,0]+dx]
    return v
rng = np.random.default_rng(1)
L = s["light"]; c = np.array([15.5]*3)
# points inside the medium (trilinear st > 0) near the lit side
P = rng.uniform(4, 28, size=(200000, 3))
stP = tri(st, P); P = P[stP > 0]
exact = np.zeros(len(P))
for k in range(400):
    q = P + (L - P) * (k + 0.5) / 400
    exact += tri(st, q)
exact *= np.linalg.norm(L - P, axis=1) / 400
interp = tri(tau, P)
# weight: single-scatter contribution ~ st * exp(-tau) (ignoring the eye path)
w = tri(st, P)
for lo, hi in ((0, 0.5), (0.5, 1), (1, 2), (2, 4), (4, 100)):
    m = (exact >= lo) & (exact < hi)
    print("exact tau in [%g,%g): n %d, mean exp(-interp)/exp(-exact) %.4f, mean interp-exact %.4f" % (lo, hi, m.sum(), np.mean(np.exp(-(interp-exact))[m]), np.mean((interp-exact)[m])))
tot = np.sum(w*np.exp(-interp)) / np.sum(w*np.exp(-exact))
print("st-weighted direct-light ratio interp/exact:", tot)
# lattice points themselves: marched tau vs exact
# at the lattice points
zz, yy, xx = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
Q = np.stack([xx.ravel(), yy.ravel(), zz.ravel()], 1).astype(float)
inside = st.ravel() > 0
Q = Q[inside]
ex = np.zeros(len(Q))
for k in range(800):
    q = Q + (L - Q) * (k + 0.5) / 800
    ex += tri(st, q)
ex *= np.linalg.norm(L - Q, axis=1) / 800
lat = tau.ravel()[inside]
for lo, hi in ((0, 0.5), (0.5, 1), (1, 2), (2, 4)):
    m = (ex >= lo) & (ex < hi)
    print("lattice points, exact tau in [%g,%g): n %d, mean (marched - exact) %.4f" % (lo, hi, m.sum(), np.mean((lat - ex)[m])))
# the render's estimate: march one spacing (z reach <= 0.5) towards the light, then interpolate
d = L - P; dist = np.linalg.norm(d, axis=1); u = d / dist[:, None]
m = np.minimum(1.0, dist)
m = np.where(np.abs(u[:, 2]) * m > 0.5, 0.5 / np.abs(u[:, 2]), m)
Y = P + u * m[:, None]
seg = np.zeros(len(P))
for k in range(2):
    seg += tri(st, P + u * (m * (k + 0.5) / 2)[:, None])
seg *= m / 2
est = tri(tau, Y) + seg
for lo, hi in ((0, 0.5), (0.5, 1), (1, 2), (2, 4)):
    mm = (exact >= lo) & (exact < hi)
    print("render estimate, exact tau in [%g,%g): mean exp ratio %.4f, mean (est - exact) %.4f" % (lo, hi, np.mean(np.exp(-(est - exact))[mm]), np.mean((est - exact)[mm])))
print("st-weighted ratio, estimate/exact:", np.sum(w*np.exp(-est)) / np.sum(w*np.exp(-exact)), " m mean", m.mean())
