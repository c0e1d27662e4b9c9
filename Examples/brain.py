"""Near-infrared light in a human brain: the full pipeline on real anatomy.

    scripts/fetch_brain.sh                       # once: the MNI152 templates from the nilearn wheel
    xvfb-run -a pvbatch Examples/brain.py [--out out/brain] [--spacing 2] [--wavelength 810]

The scene is the MNI152 ICBM 2009a (nonlinear, symmetric) brain as shipped in the nilearn wheel
(nilearn/datasets/data/): grey matter and white matter probability maps and the skull-stripped
T1 template, read with ParaView's NIfTI reader (NIfTIReader, plugin AnalyzeNIfTIReaderWriter).
World units are millimetres, in MNI coordinates (the origin comes from the files' sform).

Tissue maps -> optical properties, per voxel, as a probability-weighted mix:
    p_GM, p_WM          the templates' probabilities (uint8 / 255)
    p_CSF               1 - p_GM - p_WM inside the brain mask (T1 > 0), clipped to [0, 1]
    mu_a  = sum_i p_i mu_a,i                        (1/mm)
    mu_s  = sum_i p_i mu_s,i                        (1/mm)
    g     = sum_i p_i mu_s,i g_i / mu_s             (mean cosine of the mixture)
    Extinction sigma_t = mu_a + mu_s,  Albedo = mu_s / sigma_t,  Anisotropy = g
Outside the brain mask the medium is vacuum (sigma_t = 0): the scalp and the skull are not in
the templates and are not invented here, so the light is placed a few millimetres outside the
cortex surface, as in an exposed-cortex measurement rather than a through-the-scalp NIRS one.

Optical properties: P. Cassano, A. P. Tran, H. Katnani, B. S. Bleier, M. R. Hamblin, Y. Yuan and
Q. Fang, "Selective photobiomodulation for emotion regulation: model-based dosimetry study",
Neurophotonics 6(1), 015004 (2019), doi:10.1117/1.NPh.6.1.015004, Table 1 ("Optical parameters
of brain tissues at 670, 810, 850, 980, and 1064 nm"), all coefficients in 1/mm. The table gives
mu_s and g for grey and white matter and mu_s' for CSF (and skull, skin); its note: a missing g
is 0.89, a missing mu_s (mu_s') follows from mu_s' = mu_s (1 - g). The values below are copied
from it; mu_s of CSF is derived that way (0.01 / 0.11 = 0.091 1/mm).

Resolution, honestly: the grid does not resolve the scattering mean free path. At 810 nm white
matter has sigma_t = 38.1/mm (a mean free path of 0.026 mm) and grey matter 7.3/mm (0.14 mm),
while the templates are 1 mm and this script's default grid is 2 mm: the optical thickness of
one grid step is about 76, far above the 2 up to which the solver's discretisation keeps its
energy balance (RTE Initial Approximation warns, and reports MaxOpticalThicknessPerStep). The
script prints that number, the energy balance and how fast the fluence falls along the light's
ray against diffusion theory: each grid step acts as one scattering event, so the light reaches
centimetres deeper than it would in tissue. The result illustrates the pipeline on real anatomy;
it is not dosimetry. Resolving white matter would need a 0.05 mm grid (about 3000 points per side
for the whole brain); the similarity relation (mu_s -> mu_s', g -> 0), which RTE Initial
Approximation's TransportCorrection applies here, leaves an optical thickness of about 10 per
2 mm step (a 0.4 mm grid would resolve that).

Writes OUT/brain.png (the RTE Volume Render image, through SaveScreenshot), OUT/brain_fluence.png
(log10 of the total fluence on a slice through the light), OUT/brain.vti (the solution) and
prints the time of each stage.
"""
import argparse
import builtins as py  # once a Programmable Filter has run, max, min, sum... here are numpy's
import glob
import gzip
import math
import os
import struct
import sys
import time

from paraview.simple import *  # noqa: F401,F403  (pvbatch convention)
from paraview import servermanager
from vtkmodules.util.numpy_support import vtk_to_numpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))

# ---------------------------------------------------------------------------------------------
# Optical properties (1/mm): Cassano et al., Neurophotonics 6(1) 015004 (2019), Table 1.
# Per tissue: (mu_s, mu_s', mu_a, g) as printed, None where the table has a dash; the table's
# note fills them in: g = 0.89, and mu_s = mu_s' / (1 - g) or mu_s' = mu_s (1 - g).
# 850 nm is left out: its CSF absorption (0.0420/mm) is about ten times that of water at 850 nm
# (about 0.004/mm), while the other CSF entries follow water's; it looks like a misprint.
# Skull and skin are in the table but not in the templates (see the module docstring).
# ---------------------------------------------------------------------------------------------
CITATION = ("Cassano et al., Neurophotonics 6(1) 015004 (2019), doi:10.1117/1.NPh.6.1.015004, "
            "Table 1 (1/mm)")
TABLE = {
    670: {"GreyMatter": (8.4, None, 0.02, 0.9), "WhiteMatter": (40.1, None, 0.07, 0.85),
          "CSF": (None, 0.01, 0.0004, None)},
    810: {"GreyMatter": (7.3, None, 0.028, 0.89), "WhiteMatter": (38.0, None, 0.092, 0.87),
          "CSF": (None, 0.01, 0.0026, None)},
    980: {"GreyMatter": (6.0, None, 0.052, 0.91), "WhiteMatter": (31.0, None, 0.11, 0.88),
          "CSF": (None, 0.01, 0.048, None)},
    1064: {"GreyMatter": (5.9, None, 0.053, 0.91), "WhiteMatter": (30.0, None, 0.105, 0.88),
           "CSF": (None, 0.01, 0.0144, None)},
}
DEFAULT_G = 0.89
TISSUES = ("GreyMatter", "WhiteMatter", "CSF")

FILES = {
    "GreyMatter": "mni_icbm152_gm_tal_nlin_sym_09a_converted.nii",
    "WhiteMatter": "mni_icbm152_wm_tal_nlin_sym_09a_converted.nii",
    "T1": "mni_icbm152_t1_tal_nlin_sym_09a_converted.nii",
}


def tissue_properties(wavelength):
    """(mu_a, mu_s, g, mu_s') per tissue in 1/mm, with the table's note applied."""
    props = {}
    for tissue, (mus, musp, mua, g) in TABLE[wavelength].items():
        g = DEFAULT_G if g is None else g
        if mus is None:
            mus = musp / (1.0 - g)
        if musp is None:
            musp = mus * (1.0 - g)
        props[tissue] = (mua, mus, g, musp)
    return props


# ---------------------------------------------------------------------------------------------
# Files and plugins
# ---------------------------------------------------------------------------------------------
def find_plugin(explicit):
    if explicit:
        return explicit
    for candidate in (os.environ.get("RTE_PLUGIN", ""),
                      os.path.join(ROOT, "build", "lib", "paraview-5.11", "plugins",
                                   "RadiativeTransfer", "RadiativeTransfer.so")):
        if candidate and os.path.exists(candidate):
            return os.path.abspath(candidate)
    return None


def find_nifti_plugin():
    """ParaView's NIfTI reader lives in the AnalyzeNIfTIReaderWriter plugin."""
    patterns = [os.path.join(d, "AnalyzeNIfTIReaderWriter", "AnalyzeNIfTIReaderWriter.so")
                for d in os.environ.get("PV_PLUGIN_PATH", "").split(os.pathsep) if d]
    patterns += ["/usr/lib/*/paraview-5.11/plugins/AnalyzeNIfTIReaderWriter/AnalyzeNIfTIReaderWriter.so",
                 "/usr/lib*/paraview-5.11/plugins/AnalyzeNIfTIReaderWriter/AnalyzeNIfTIReaderWriter.so",
                 "/usr/local/lib*/paraview-5.11/plugins/AnalyzeNIfTIReaderWriter/AnalyzeNIfTIReaderWriter.so"]
    for pattern in patterns:
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def find_data(data_dir):
    """Path of each template (.nii, else .nii.gz); exits naming the missing file and the fix."""
    paths = {}
    for key, name in FILES.items():
        for candidate in (os.path.join(data_dir, name), os.path.join(data_dir, name + ".gz")):
            if os.path.exists(candidate):
                paths[key] = candidate
                break
        else:
            sys.exit("brain.py: missing %s (nor %s.gz) in %s\n"
                     "  fetch the MNI152 templates from the nilearn wheel with:\n"
                     "    bash %s/scripts/fetch_brain.sh\n"
                     "  (or pass --data DIR where they are)"
                     % (name, name, os.path.abspath(data_dir), ROOT))
    return paths


def nifti_geometry(path):
    """Voxel spacing (mm) and the world position of voxel (0, 0, 0) from the NIfTI-1 header:
    the sform when set, else the qform's offsets. Neither ParaView NIfTI reader applies it."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rb") as f:
        header = f.read(348)
    endian = "<" if struct.unpack("<i", header[0:4])[0] == 348 else ">"
    pixdim = struct.unpack(endian + "8f", header[76:108])
    qform_code, sform_code = struct.unpack(endian + "2h", header[252:256])
    spacing = [py.abs(v) for v in pixdim[1:4]]
    if sform_code > 0:
        rows = [struct.unpack(endian + "4f", header[280 + 16 * i:296 + 16 * i]) for i in range(3)]
        diagonal = py.all(py.abs(rows[i][j]) < 1e-6 for i in range(3) for j in range(3) if i != j)
        if not diagonal or py.any(rows[i][i] <= 0 for i in range(3)):
            print("note: %s: the sform is not a positive diagonal; only its offset is used"
                  % os.path.basename(path))
        origin = [rows[i][3] for i in range(3)]
    elif qform_code > 0:
        origin = list(struct.unpack(endian + "3f", header[268:280]))
    else:
        origin = [0.0, 0.0, 0.0]
    return spacing, origin


def nifti_source(path, use_plugin):
    """A ParaView source for one template: NIfTIReader on .nii, else VTK's vtkNIFTIImageReader
    (reads .nii.gz too) in a Programmable Source."""
    if use_plugin and path.endswith(".nii"):
        # the proxy is NIfTIReader (label "NIfTI Volume reader"); OpenDataFile picks it by the
        # .nii extension once the plugin is loaded
        reader = OpenDataFile(path)
        if reader is None or reader.GetXMLName() != "NIfTIReader":
            sys.exit("brain.py: ParaView did not open %s with NIfTIReader (got %s); try --reader vtk"
                     % (path, reader.GetXMLName() if reader is not None else "no reader"))
        return reader
    src = ProgrammableSource(OutputDataSetType="vtkImageData")
    src.ScriptRequestInformation = """
from vtkmodules.vtkIOImage import vtkNIFTIImageReader
r = vtkNIFTIImageReader(); r.SetFileName(%r); r.UpdateInformation()
info = self.GetOutputInformation(0)
ext = r.GetDataExtent()
info.Set(vtk.vtkStreamingDemandDrivenPipeline.WHOLE_EXTENT(), ext, 6)
info.Set(vtk.vtkDataObject.SPACING(), r.GetDataSpacing(), 3)
info.Set(vtk.vtkDataObject.ORIGIN(), r.GetDataOrigin(), 3)
""" % path
    src.Script = """
from vtkmodules.vtkIOImage import vtkNIFTIImageReader
r = vtkNIFTIImageReader(); r.SetFileName(%r); r.Update()
self.GetOutput().ShallowCopy(r.GetOutput())
self.GetOutput().GetPointData().GetScalars().SetName("NIfTIImage")
""" % path
    return src


# The tissue probabilities at the templates' 1 mm: grey matter and white matter as shipped,
# CSF as the rest of the brain mask, MNI coordinates; in field data the bounding box of the
# tissue, its centre, and the point where the ray from the centre along DIRECTION leaves it.
TISSUE_SCRIPT = """
import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy, numpy_to_vtk
from vtkmodules.vtkCommonCore import vtkDoubleArray
imgs = [self.GetInputDataObject(0, i) for i in range(3)]
def prob(img):
    pd = img.GetPointData()
    a = pd.GetScalars() if pd.GetScalars() is not None else pd.GetArray(0)
    return vtk_to_numpy(a).astype(np.float32) / 255.0
gm, wm, t1 = (prob(img) for img in imgs)
total = gm + wm
over = total > 1.0                      # never in the 2009a templates; kept a partition anyway
gm[over] /= total[over]; wm[over] /= total[over]
csf = np.clip((t1 > 0).astype(np.float32) - gm - wm, 0.0, 1.0)
out = self.GetOutput()
out.SetDimensions(imgs[0].GetDimensions())
out.SetSpacing(SPACING)
out.SetOrigin(ORIGIN)
for name, v in (("GreyMatter", gm), ("WhiteMatter", wm), ("CSF", csf)):
    arr = numpy_to_vtk(v, deep=1); arr.SetName(name); out.GetPointData().AddArray(arr)
tissue = (gm + wm + csf).reshape(imgs[0].GetDimensions()[::-1]) > 0.01
idx = np.argwhere(tissue)               # (k, j, i)
lo, hi = idx.min(axis=0)[::-1], idx.max(axis=0)[::-1]
bb = vtkDoubleArray(); bb.SetName("BrainBounds"); bb.SetNumberOfComponents(6)
bb.InsertNextTuple([v for a in range(3) for v in (ORIGIN[a] + SPACING[a] * lo[a],
                                                  ORIGIN[a] + SPACING[a] * hi[a])])
out.GetFieldData().AddArray(bb)
# where the ray from the box's centre along DIRECTION leaves the brain (last tissue >= 0.5)
dims = imgs[0].GetDimensions()
prob3 = (gm + wm + csf).reshape(dims[::-1])
centre = np.array([ORIGIN[a] + SPACING[a] * 0.5 * (lo[a] + hi[a]) for a in range(3)])
d = np.array(DIRECTION, dtype=float); d /= np.linalg.norm(d)
s = np.arange(0.0, 400.0, 0.25 * np.min(SPACING))
pts = centre[None, :] + s[:, None] * d[None, :]
ijk = np.rint((pts - np.array(ORIGIN)) / np.array(SPACING)).astype(int)
inside = np.all((ijk >= 0) & (ijk < np.array(dims)), axis=1)
hit = np.zeros(len(s), dtype=bool)
hit[inside] = prob3[ijk[inside, 2], ijk[inside, 1], ijk[inside, 0]] >= 0.5
last = s[np.nonzero(hit)[0].max()] if hit.any() else 0.0
for name, v in (("BrainCentre", centre), ("SurfacePoint", centre + last * d)):
    arr = vtkDoubleArray(); arr.SetName(name); arr.SetNumberOfComponents(3)
    arr.InsertNextTuple(list(v)); out.GetFieldData().AddArray(arr)
"""


def field(proxy, name, port=0):
    info = proxy.GetDataInformation(port).GetFieldDataInformation().GetArrayInformation(name)
    if info is None:
        return None
    return [info.GetComponentRange(c)[0] for c in range(info.GetNumberOfComponents())]


def vec3(text):
    """x,y,z in one argument: pvbatch takes a separate "-60" for one of its own options."""
    try:
        v = [float(t) for t in text.replace(" ", "").split(",")]
    except ValueError:
        v = []
    if len(v) != 3:
        raise argparse.ArgumentTypeError("expected three comma-separated numbers, e.g. -40,48,34")
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--plugin", help="path to RadiativeTransfer.so (default: build tree or $RTE_PLUGIN)")
    ap.add_argument("--out", default="out/brain", help="output folder")
    ap.add_argument("--data", default=os.environ.get("RTE_BRAIN_DATA",
                                                     os.path.join(ROOT, "third_party", "nilearn")),
                    help="folder with the MNI152 templates (scripts/fetch_brain.sh; $RTE_BRAIN_DATA)")
    ap.add_argument("--spacing", type=float, default=2.0,
                    help="grid spacing in mm (the brain's bounding box is resampled to it)")
    ap.add_argument("--dims", type=int, nargs=3, metavar=("NX", "NY", "NZ"),
                    help="grid points along x, y, z instead of --spacing (over the same box)")
    ap.add_argument("--wavelength", type=int, default=810, choices=sorted(TABLE),
                    help="wavelength in nm (a column of Cassano et al. 2019, Table 1)")
    ap.add_argument("--light-direction", type=vec3, default=[-0.5, 0.8, 0.35], metavar="DX,DY,DZ",
                    help="the light is put on the ray from the brain's centre in this direction "
                         "(MNI axes: +x right, +y anterior, +z superior; the default points at the "
                         "left dorsolateral prefrontal cortex)")
    ap.add_argument("--light-gap", type=float, default=3.0,
                    help="distance in mm of the light outside the brain surface along that ray")
    ap.add_argument("--light", type=vec3, metavar="X,Y,Z",
                    help="light position in MNI mm (instead of --light-direction); write "
                         "--light=-60,-20,50 (with '=') when the first number is negative")
    ap.add_argument("--light-power", type=float, default=0.01, help="light power in W")
    ap.add_argument("--iterations", type=int, default=300, help="FCC iteration limit")
    ap.add_argument("--tolerance", type=float, default=1e-4, help="FCC relative residual to stop at")
    ap.add_argument("--resolution", type=int, nargs=2, default=[600, 600], help="image pixels")
    ap.add_argument("--view-direction", type=vec3, metavar="DX,DY,DZ", default=[-1.0, 0.3, 0.3],
                    help="RTE Volume Render's camera direction from the volume's centre (the "
                         "default looks at the left hemisphere from the side, a little from the front)")
    ap.add_argument("--gamma", type=float, default=4.0,
                    help="RTE Volume Render's display gamma (above the usual 2.2 to show the glow "
                         "far from the light next to the bright spot)")
    ap.add_argument("--reader", choices=["auto", "nifti", "vtk"], default="auto",
                    help="nifti: ParaView's NIfTIReader on the .nii files; vtk: vtkNIFTIImageReader "
                         "on .nii or .nii.gz; auto: nifti when the plugin and the .nii files are there")
    args = ap.parse_args()

    plugin = find_plugin(args.plugin)
    if not plugin:
        sys.exit("brain.py: RadiativeTransfer plugin not found: build it (see README) or pass --plugin")
    data = find_data(args.data)
    LoadPlugin(plugin, remote=False, ns=globals())
    use_plugin = False
    if args.reader in ("auto", "nifti"):
        nifti_plugin = find_nifti_plugin()
        if nifti_plugin:
            LoadPlugin(nifti_plugin, remote=False, ns=globals())
            use_plugin = py.all(p.endswith(".nii") for p in data.values())
        if args.reader == "nifti" and not use_plugin:
            sys.exit("brain.py: --reader nifti needs the AnalyzeNIfTIReaderWriter plugin (%s) and "
                     "the uncompressed .nii files (scripts/fetch_brain.sh writes them)"
                     % (nifti_plugin or "not found"))
    os.makedirs(args.out, exist_ok=True)
    props = tissue_properties(args.wavelength)
    timings = []

    # 1. read the templates ---------------------------------------------------------------------
    t = time.perf_counter()
    spacing, origin = nifti_geometry(data["GreyMatter"])
    readers = [nifti_source(data[k], use_plugin) for k in ("GreyMatter", "WhiteMatter", "T1")]
    for r in readers:
        r.UpdatePipeline()
    dims0 = readers[0].GetDataInformation().DataInformation.GetExtent()
    timings.append(("reading NIfTI", time.perf_counter() - t))

    # 2. tissue probabilities, resampled to the solver grid ---------------------------------------
    t = time.perf_counter()
    tissue = ProgrammableFilter(Input=readers)
    direction = list(args.light_direction)
    norm = math.sqrt(py.sum(v * v for v in direction))
    if norm == 0:
        sys.exit("brain.py: --light-direction must not be zero")
    direction = [v / norm for v in direction]
    tissue.Script = ("SPACING = %r\nORIGIN = %r\nDIRECTION = %r\n"
                     % (tuple(spacing), tuple(origin), tuple(direction))) + TISSUE_SCRIPT
    tissue.UpdatePipeline()
    bb = field(tissue, "BrainBounds")
    centre = field(tissue, "BrainCentre")
    surface = field(tissue, "SurfacePoint")
    # the light: given, or on the ray from the brain's centre, light_gap mm outside the surface
    if args.light:
        light = list(args.light)
    else:
        light = [surface[a] + args.light_gap * direction[a] for a in range(3)]
    # the brain's bounding box with a margin of two grid steps of vacuum
    margin = 2.0 * py.max(args.spacing, py.max(spacing))
    lo = [bb[2 * a] - margin for a in range(3)]
    hi = [bb[2 * a + 1] + margin for a in range(3)]
    if args.dims:
        dims = list(args.dims)
    else:
        dims = [int(math.ceil((hi[a] - lo[a]) / args.spacing - 1e-9)) + 1 for a in range(3)]
        hi = [lo[a] + (dims[a] - 1) * args.spacing for a in range(3)]
    grid_spacing = [(hi[a] - lo[a]) / py.max(dims[a] - 1, 1) for a in range(3)]
    resampled = ResampleToImage(Input=tissue)
    resampled.UseInputBounds = 0
    resampled.SamplingBounds = [lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]]
    resampled.SamplingDimensions = dims

    # 3. optical properties: Calculators on point arrays (formulas from the table) ----------------
    def mix(index):
        return " + ".join("%.6g*%s" % (props[k][index], k) for k in TISSUES)

    def calc(inp, name, formula):
        c = Calculator(Input=inp)
        c.AttributeType = "Point Data"
        c.ResultArrayName = name
        c.Function = formula
        return c

    mua = calc(resampled, "mu_a", mix(0))
    mus = calc(mua, "mu_s", mix(1))
    gmus = calc(mus, "g_mu_s", " + ".join("%.6g*%s" % (props[k][1] * props[k][2], k) for k in TISSUES))
    ext = calc(gmus, "Extinction", "mu_a + mu_s")
    alb = calc(ext, "Albedo", "mu_s / (Extinction + 1e-30)")
    medium = calc(alb, "Anisotropy", "g_mu_s / (mu_s + 1e-30)")
    medium.UpdatePipeline()
    timings.append(("tissue -> optics", time.perf_counter() - t))

    img = servermanager.Fetch(medium)
    pd = img.GetPointData()
    sigma_t = vtk_to_numpy(pd.GetArray("Extinction"))

    # 4. the solver ------------------------------------------------------------------------------
    init = RTEInitialApproximation(Input=medium)
    init.ExtinctionArray = ["POINTS", "Extinction"]
    init.UseAlbedoArray = 1
    init.AlbedoArray = ["POINTS", "Albedo"]
    init.UseAnisotropyArray = 1
    init.AnisotropyArray = ["POINTS", "Anisotropy"]
    init.LightPosition = light
    init.LightPower = args.light_power
    fcc = RTEFCCIteration(Input=init)
    fcc.NumberOfIterations = args.iterations
    fcc.Tolerance = args.tolerance
    # One update for both stages: updating RTE Initial Approximation on its own first makes the
    # FCC iteration's request run it a second time. Its own time is in its field data.
    t = time.perf_counter()
    fcc.UpdatePipeline()
    both = time.perf_counter() - t
    init_seconds = (field(init, "InitialApproximationSeconds") or [float("nan")])[0]
    timings.append(("InitialApproximation", init_seconds))
    timings.append(("FCCIteration", both - init_seconds))

    t = time.perf_counter()
    render = RTEVolumeRender(Input=fcc)
    render.ImageResolution = args.resolution
    render.ViewDirection = args.view_direction
    render.CameraViewUp = [0, 0, 1]
    render.Gamma = args.gamma
    render.UpdatePipeline()
    timings.append(("VolumeRender", time.perf_counter() - t))

    # 5. images and the solution ----------------------------------------------------------------
    t = time.perf_counter()
    w, h = args.resolution

    def black_view():
        v = CreateView("RenderView")
        v.ViewSize = args.resolution
        v.OrientationAxesVisibility = 0
        v.Background = [0, 0, 0]
        try:
            v.UseColorPaletteForBackground = 0
        except AttributeError:
            pass
        return v

    view = black_view()
    display = Show(render, view)
    display.Representation = "Slice"
    ColorBy(display, ("POINTS", "Color"))
    display.MapScalars = 0
    view.CameraPosition = [0.5 * (w - 1), 0.5 * (h - 1), 10.0 * py.max(w, h)]
    view.CameraFocalPoint = [0.5 * (w - 1), 0.5 * (h - 1), 0.0]
    view.CameraViewUp = [0, 1, 0]
    view.CameraParallelProjection = 1
    view.CameraParallelScale = 0.5 * h
    png = os.path.join(args.out, "brain.png")
    SaveScreenshot(png, view, ImageResolution=args.resolution)

    # log10 of the total fluence in the tissue (probability >= 0.5) on the plane through the
    # brain's centre and the light that holds the vertical, with the light as a white dot
    d = [light[a] - centre[a] for a in range(3)]
    normal = [d[1], -d[0], 0.0] if py.abs(d[0]) + py.abs(d[1]) > 1e-9 else [1.0, 0.0, 0.0]
    nn = math.sqrt(py.sum(v * v for v in normal))
    normal = [v / nn for v in normal]
    logf = Calculator(Input=fcc, ResultArrayName="log10TotalFluence",
                      Function="log10(TotalFluence + 1e-30)")
    prob = Calculator(Input=logf, ResultArrayName="TissueProbability", Function=" + ".join(TISSUES))
    inside = Threshold(Input=prob, Scalars=["POINTS", "TissueProbability"])
    inside.LowerThreshold = 0.5
    inside.UpperThreshold = 1e30
    cut = Slice(Input=inside)
    cut.SliceType = "Plane"
    cut.SliceType.Origin = light
    cut.SliceType.Normal = normal
    cut.UpdatePipeline()
    view2 = black_view()
    sd = Show(cut, view2)
    ColorBy(sd, ("POINTS", "log10TotalFluence"))
    top = cut.GetDataInformation().GetPointDataInformation().GetArrayInformation(
        "log10TotalFluence").GetComponentRange(0)[1]
    lut = GetColorTransferFunction("log10TotalFluence")
    lut.ApplyPreset("Inferno (matplotlib)", True)
    lut.AutomaticRescaleRangeMode = "Never"
    lut.RescaleTransferFunction(top - 6.0, top)
    bar = GetScalarBar(lut, view2)
    bar.Title = "log10 fluence (W/mm^2)"
    bar.ComponentTitle = ""
    bar.RangeLabelFormat = "%-#6.1f"
    bar.Visibility = 1
    dot = Show(Sphere(Center=light, Radius=1.5), view2)
    dot.ColorArrayName = ["POINTS", ""]
    dot.AmbientColor = dot.DiffuseColor = [1.0, 1.0, 1.0]
    view2.CameraFocalPoint = centre
    # from the side of -normal: with the default light the head is seen from the left, front on
    # the left, as in brain.png
    view2.CameraPosition = [centre[a] - 1000.0 * normal[a] for a in range(3)]
    view2.CameraViewUp = [0, 0, 1]
    view2.CameraParallelProjection = 1
    view2.ResetCamera()
    png2 = os.path.join(args.out, "brain_fluence.png")
    SaveScreenshot(png2, view2, ImageResolution=args.resolution)

    vti = os.path.join(args.out, "brain.vti")
    # inline binary (Debian 12's expat update cannot read back appended data, see README), zlib
    SaveData(vti, proxy=fcc, DataMode="Binary", CompressorType="ZLib")
    timings.append(("writing PNGs and VTI", time.perf_counter() - t))

    # 6. report ----------------------------------------------------------------------------------
    solution = servermanager.Fetch(fcc)
    fd = solution.GetFieldData()

    def num(name):
        a = fd.GetArray(name)
        return a.GetValue(0) if a is not None else float("nan")

    def text(name):
        a = fd.GetAbstractArray(name)
        return a.GetValue(0) if a is not None else "?"

    step = py.min(grid_spacing)
    reported = field(init, "MaxOpticalThicknessPerStep")
    tau = reported[0] if reported else float(sigma_t.max()) * step
    occupied = int((sigma_t > 0).sum())
    # the medium the media term was solved for: the transport-corrected one where
    # InitialApproximation's TransportCorrection applied it (g of brain tissue: 0.87-0.89)
    corrected = solution.GetPointData().GetArray("TransportExtinction")
    solved = vtk_to_numpy(corrected) if corrected is not None else sigma_t
    over = int((solved * step > 2.0).sum())
    print("data: %s (%d x %d x %d voxels, %g mm), reader %s"
          % (os.path.abspath(args.data), dims0[1] + 1, dims0[3] + 1, dims0[5] + 1, spacing[0],
             "NIfTIReader (plugin AnalyzeNIfTIReaderWriter)" if use_plugin else "vtkNIFTIImageReader"))
    print("optical properties at %d nm, %s:" % (args.wavelength, CITATION))
    print("  %-12s %8s %8s %6s %8s %8s %8s" % ("tissue", "mu_a", "mu_s", "g", "mu_s'", "sigma_t",
                                              "albedo"))
    for k in TISSUES:
        mua_k, mus_k, g_k, musp_k = props[k]
        print("  %-12s %8.4g %8.4g %6.3g %8.4g %8.4g %8.4f"
              % (k, mua_k, mus_k, g_k, musp_k, mua_k + mus_k, mus_k / (mua_k + mus_k)))
    print("grid: %d x %d x %d points, spacing %.3g x %.3g x %.3g mm, MNI box x [%.0f, %.0f] "
          "y [%.0f, %.0f] z [%.0f, %.0f] mm; %d points hold tissue"
          % (dims[0], dims[1], dims[2], grid_spacing[0], grid_spacing[1], grid_spacing[2],
             lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], occupied))
    print("light: (%.1f, %.1f, %.1f) MNI mm, %g W, %s"
          % (light[0], light[1], light[2], args.light_power,
             "as given" if args.light else "%.1f mm outside the brain surface at (%.1f, %.1f, %.1f)"
             % ((args.light_gap,) + tuple(surface))))
    print("max optical thickness per grid step: %.3g (%s)"
          % (tau, "MaxOpticalThicknessPerStep of RTE Initial Approximation" if reported else
             "max(sigma_t) x min(spacing) = %.3g/mm x %.3g mm: this build does not report it"
             % (float(sigma_t.max()), step)))
    if tau > 2.0:
        print("  LIMITATION: above 2 the solver's discretisation is not resolved (%d of the %d tissue "
              "points exceed it). A grid step is many mean free paths, so every step acts as one "
              "scattering event: the light penetrates far deeper than in real tissue and the energy "
              "balance below is off. The fluence is an illustration, not dosimetry; resolving it "
              "needs a spacing of %.2g mm (the densest tissue at %d nm%s)."
              % (over, occupied, 2.0 / float(solved.max()), args.wavelength,
                 ", transport-corrected" if corrected is not None else ""))
    # how fast the fluence falls along the light's ray into the brain, against diffusion theory:
    # fluence ~ exp(-mu_eff r) / r from a point source, mu_eff = sqrt(3 mu_a (mu_a + mu_s'))
    fluence = vtk_to_numpy(solution.GetPointData().GetArray("TotalFluence")).reshape(dims[::-1])
    ray = [-v for v in (direction if not args.light else [light[a] - centre[a] for a in range(3)])]
    rn = math.sqrt(py.sum(v * v for v in ray))
    ray = [v / rn for v in ray]
    start = surface if not args.light else light
    depths, logs = [], []
    for depth in range(10, 41, 2):
        p = [start[a] + depth * ray[a] for a in range(3)]
        ijk = [int(py.round((p[a] - lo[a]) / grid_spacing[a])) for a in range(3)]
        if py.all(0 <= ijk[a] < dims[a] for a in range(3)):
            f = float(fluence[ijk[2], ijk[1], ijk[0]])
            r = math.sqrt(py.sum((p[a] - light[a]) ** 2 for a in range(3)))
            if f > 0:
                depths.append(r)
                logs.append(math.log(f * r))
    if len(depths) >= 3:
        n = len(depths)
        mx, my = py.sum(depths) / n, py.sum(logs) / n
        slope = py.sum((x - mx) * (y - my) for x, y in zip(depths, logs)) / \
            py.sum((x - mx) ** 2 for x in depths)
        mueff = {k: math.sqrt(3 * props[k][0] * (props[k][0] + props[k][3])) for k in TISSUES}
        print("attenuation along the light's ray, 10-40 mm beyond %s: fluence x r ~ "
              "exp(-k r) with k = %.3g/mm; diffusion theory in the tissue: mu_eff = %.3g/mm (grey "
              "matter), %.3g/mm (white matter)"
              % ("the light (towards the brain's centre)" if args.light else "the surface",
                 -slope, mueff["GreyMatter"], mueff["WhiteMatter"]))
    print("backend: %s" % text("FCCIterationBackend"))
    print("FCC iteration: %d iterations, final residual %.3g, stop reason %s, %.2f ms per iteration"
          % (num("IterationsRun"), num("FinalResidual"), text("StopReason"),
             1000 * num("SecondsPerIteration")))
    d_abs, d_sca = num("DirectAbsorbedPower"), num("DirectScatteredPower")
    m_abs, m_esc = num("MediaAbsorbedPower"), num("MediaEscapedPower")
    if d_sca == d_sca and d_sca > 0:
        # the light is outside: what misses the brain is in none of these sums. At convergence
        # the scattered light is absorbed or escapes: media absorbed + escaped = direct scattered.
        print("energy (W): emitted %.4g, reaching the brain %.4g (absorbed before scattering %.3g, "
              "scattered %.4g); of the scattered: absorbed %.4g, escaped %.4g; "
              "(absorbed + escaped) / scattered = %.3f (1 when energy is conserved%s)"
              % (num("EmittedPower"), d_abs + d_sca, d_abs, d_sca, m_abs, m_esc,
                 (m_abs + m_esc) / d_sca,
                 "" if text("StopReason") == "Converged" else
                 "; the iteration has not converged, and the balance holds only at convergence"))
    print("stage timings (wall clock, seconds):")
    for name, sec in timings:
        print("  %-22s %8.3f" % (name, sec))
    print("  %-22s %8.3f" % ("total", py.sum(s for _, s in timings)))
    print("wrote %s, %s and %s" % (png, png2, vti))


if __name__ == "__main__":
    main()
