"""What Reference.MitsubaImages and Examples/analysis/image_variants.py share: the medium of a
Mitsuba reference file as a ParaView source, RTE Volume Render at the reference's camera
(SUPERSAMPLE^2 rays per pixel, averaged: Mitsuba's pixel is the average over the pixel), and the
relative L2 of two images. Import after paraview.simple and the plugin are loaded."""
import numpy as np
from paraview import servermanager
from paraview.simple import Delete, TrivialProducer
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

SUPERSAMPLE = 3


def medium_source(ref):
    """A TrivialProducer of the reference's medium: Extinction, Albedo, Anisotropy point arrays."""
    st = ref["sigma_t"]
    nz, ny, nx = st.shape
    img = vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*[float(v) for v in ref["spacing"]])
    img.SetOrigin(*[float(v) for v in ref["origin"]])
    for name, key in (("Extinction", "sigma_t"), ("Albedo", "albedo"), ("Anisotropy", "anisotropy")):
        a = numpy_to_vtk(np.ascontiguousarray(ref[key], dtype=np.float32).ravel(), deep=1)
        a.SetName(name)
        img.GetPointData().AddArray(a)
    src = TrivialProducer()
    src.GetClientSideObject().SetOutput(img)
    return src


def render(volume_render, solution, ref, include_media, backend, backends):
    """The radiance image at the reference's camera (h x w), each pixel the mean of SUPERSAMPLE^2
    rays; `volume_render` is paraview.simple's RTEVolumeRender; the backend that ran is added to
    the set `backends`."""
    w, h = (int(v) for v in ref["full"].shape[::-1])
    r = volume_render(Input=solution, CameraMode="Custom", CameraPosition=[float(v) for v in ref["eye"]],
                      CameraFocalPoint=[float(v) for v in ref["target"]],
                      CameraViewUp=[float(v) for v in ref["up"]], CameraViewAngle=float(ref["fov"]),
                      ImageResolution=[SUPERSAMPLE * w, SUPERSAMPLE * h], IncludeMediaTerm=include_media,
                      Backend=backend)
    img = servermanager.Fetch(r)
    Delete(r)
    backends.add(img.GetFieldData().GetAbstractArray("VolumeRenderBackend").GetValue(0))
    rad = vtk_to_numpy(img.GetPointData().GetArray("Radiance")).astype(float)
    rad = rad.reshape(SUPERSAMPLE * h, SUPERSAMPLE * w)
    return rad.reshape(h, SUPERSAMPLE, w, SUPERSAMPLE).mean(axis=(1, 3))


def relative_l2(image, reference):
    return float(np.sqrt(np.sum((image - reference) ** 2) / np.sum(reference ** 2)))
