"""Helpers for the pvbatch tests of the RadiativeTransfer plugin.

Every test prints what it measured next to its tolerance and raises (non-zero exit of pvbatch)
when a check fails. The plugin path comes from --plugin or $RTE_PLUGIN.
"""
import argparse
import math
import os
import sys

import numpy as np
from paraview import servermanager
from paraview.simple import LoadPlugin
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: F401 (used by the tests)

from checks import FAILURES, check, finish  # noqa: F401 (the tests call rtetest.check / finish)


def parse_args(extra=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--plugin", default=os.environ.get("RTE_PLUGIN"))
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "Data"))
    ap.add_argument("--work", default=os.environ.get("RTE_TEST_WORK", "."))
    if extra:
        extra(ap)
    args = ap.parse_args()
    if not args.plugin or not os.path.exists(args.plugin):
        sys.exit("plugin not found: pass --plugin or set RTE_PLUGIN (got %r)" % args.plugin)
    return args


def run_captured(fn):
    """fn() with VTK's output window captured (pvbatch prints Python output through it too, so
    only around fn): returns fn's result and the text written meanwhile (errors, warnings)."""
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
    previous = vtkOutputWindow.GetInstance()
    capture = vtkStringOutputWindow()
    vtkOutputWindow.SetInstance(capture)
    try:
        result = fn()
    finally:
        vtkOutputWindow.SetInstance(previous)
    return result, capture.GetOutput()


def load_plugin(path, ns):
    LoadPlugin(path, remote=False, ns=ns)


def fetch(proxy, port=0):
    return servermanager.Fetch(proxy, idx=port)


def point_array(data, name):
    arr = data.GetPointData().GetArray(name)
    if arr is None:
        raise AssertionError("array %r missing from the output" % name)
    return vtk_to_numpy(arr).astype(np.float64)


def field_value(data, name):
    arr = data.GetFieldData().GetAbstractArray(name)
    if arr is None:
        raise AssertionError("field data %r missing" % name)
    try:
        return arr.GetValue(0)
    except AttributeError:
        return arr.GetTuple1(0)


def grid_coordinates(image):
    """World coordinates (x, y, z) of the points, each of shape (npoints,), x fastest."""
    nx, ny, nz = image.GetDimensions()
    ox, oy, oz = image.GetOrigin()
    sx, sy, sz = image.GetSpacing()
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return (ox + sx * i).ravel(), (oy + sy * j).ravel(), (oz + sz * k).ravel()


def fibonacci_directions(n):
    s = np.arange(n) + 0.5
    z = 1.0 - 2.0 * s / n
    r = np.sqrt(1.0 - z * z)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * np.arange(n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def direct_escape_fraction(light, lo, hi, sigma_t, n=200000):
    """(1/4pi) int exp(-sigma_t d(omega)) domega for an isotropic point light in a box of
    homogeneous extinction (independent of the solver's ray marching)."""
    d = fibonacci_directions(n)
    light = np.asarray(light, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hi = np.where(d > 0, (np.asarray(hi) - light) / d, np.inf)
        t_lo = np.where(d < 0, (np.asarray(lo) - light) / d, np.inf)
    t = np.minimum(t_hi, t_lo).min(axis=1)
    return float(np.mean(np.exp(-sigma_t * t)))


def direction_offsets(data, name="MediaRadiance"):
    """The lattice offset of each component of a 12-direction array, read from the component
    names the solver writes ("(1,1,0)", ...); checks that they are the 12 FCC neighbours."""
    arr = data.GetPointData().GetArray(name)
    offsets = []
    for c in range(arr.GetNumberOfComponents()):
        label = arr.GetComponentName(c)
        offsets.append(tuple(int(v) for v in label.strip("()").split(",")))
    offsets = np.array(offsets)
    assert offsets.shape == (12, 3) and np.all((offsets ** 2).sum(axis=1) == 2), offsets
    assert len({tuple(o) for o in offsets}) == 12
    return offsets


def pixel_view(size):
    """A render view of `size` pixels that shows what is drawn pixel for pixel: no orientation
    axes, no FXAA, a black background of its own (not the colour palette's)."""
    from paraview.simple import CreateRenderView
    view = CreateRenderView()
    view.ViewSize = list(size)
    view.OrientationAxesVisibility = 0
    view.UseFXAA = 0
    view.Background = [0, 0, 0]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    return view


def cloud_solution(ns, iterations=20):
    """The 48 x 48 x 24 cloud with its albedo and anisotropy arrays, one light, and FCCIteration
    run for `iterations` sweeps (the representation tests' pipeline); returns (scene, init, fcc)."""
    scene = ns["RTEScene"](Scene="Cloud", Dimensions=[48, 48, 24])
    scene.UpdatePipeline()
    init = ns["RTEInitialApproximation"](
        Input=scene, ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1,
        AlbedoArray=["POINTS", "Albedo"], UseAnisotropyArray=1,
        AnisotropyArray=["POINTS", "Anisotropy"], LightPosition=[24.0, -12.0, 16.0], LightPower=50.0)
    fcc = ns["RTEFCCIteration"](Input=init, NumberOfIterations=iterations, Tolerance=0.0)
    fcc.UpdatePipeline()
    return scene, init, fcc
