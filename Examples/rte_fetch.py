"""Fetch a distributed solution's whole volume to the client (pvpython connected to a pvserver
of N ranks, or pvbatch under mpirun).

ParaView's `servermanager.Fetch(proxy)` of image data returns rank 0's piece only: here, rank
0's slab. `fetch_volume` fetches every rank's slab (`Fetch(proxy, rank)`), keeps the layers the
rank owns (the others are marked in `vtkGhostType`), and assembles them into one vtkImageData of
the whole extent with the chosen point arrays:

    from rte_fetch import fetch_volume
    whole = fetch_volume(fcc, ["TotalFluence", "MediaFluence"])

It moves the whole volume to the client (4 bytes per point per component and array), so pick
the arrays. Point data only (the solver's default association); for cell data, resample.
"""
import numpy as np
from paraview import servermanager
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData


def fetch_volume(proxy, arrays, port=0):
    info = proxy.GetDataInformation(port)
    whole = info.GetExtent()
    ranks = servermanager.ActiveConnection.GetNumberOfDataPartitions()
    nx, ny, nz = (whole[1] - whole[0] + 1, whole[3] - whole[2] + 1, whole[5] - whole[4] + 1)
    out = vtkImageData()
    out.SetExtent(whole)
    filled = np.zeros(nx * ny * nz, dtype=np.int32)
    values = {}
    for rank in range(ranks):
        piece = servermanager.Fetch(proxy, rank, idx=port) if ranks > 1 else servermanager.Fetch(proxy, idx=port)
        if piece is None or piece.GetNumberOfPoints() == 0:
            continue
        if out.GetNumberOfPoints() and rank == 0:
            out.SetOrigin(piece.GetOrigin())
            out.SetSpacing(piece.GetSpacing())
        e = piece.GetExtent()
        px, py, pz = e[1] - e[0] + 1, e[3] - e[2] + 1, e[5] - e[4] + 1
        ghost = piece.GetPointData().GetArray("vtkGhostType")
        owned = np.ones(px * py * pz, dtype=bool) if ghost is None else vtk_to_numpy(ghost) == 0
        k, j, i = np.meshgrid(np.arange(e[4], e[5] + 1), np.arange(e[2], e[3] + 1),
                              np.arange(e[0], e[1] + 1), indexing="ij")
        target = ((k - whole[4]) * ny + (j - whole[2])) * nx + (i - whole[0])
        target = target.ravel()[owned]
        filled[target] += 1
        for name in arrays:
            a = piece.GetPointData().GetArray(name)
            if a is None:
                raise KeyError("rank %d's piece has no point array %r" % (rank, name))
            v = vtk_to_numpy(a).reshape(px * py * pz, -1)
            if name not in values:
                values[name] = np.zeros((nx * ny * nz, v.shape[1]), dtype=v.dtype)
            values[name][target] = v[owned]
    if filled.min() != 1 or filled.max() != 1:
        raise RuntimeError("the ranks' owned layers do not cover the extent exactly once "
                           "(points covered 0 times: %d, more than once: %d)"
                           % (int((filled == 0).sum()), int((filled > 1).sum())))
    for name, v in values.items():
        a = numpy_to_vtk(v if v.shape[1] > 1 else v[:, 0], deep=1)
        a.SetName(name)
        out.GetPointData().AddArray(a)
    return out
