"""Bad input, grouped as in the issue: each case builds a pipeline that must fail with an error
naming the array or property and the offending value, produce no output, and leave the
session working. Shared by test_bad_input.py (pvbatch) and pvserver_client.py (a server).

Each case is (group, name, build(ns) -> proxy, expected substrings of the error).
"""
import os


def _scene(ns, **kw):
    kw.setdefault("Dimensions", [12, 12, 8])
    return ns["RTEScene"](Scene="Cloud", **kw)


def _init(ns, src, **kw):
    kw.setdefault("LightPosition", [6.0, 6.0, 4.0])
    return ns["RTEInitialApproximation"](Input=src, **kw)


def _calc(ns, src, name, expr, cells=False):
    return ns["PythonCalculator"](Input=src, ArrayName=name, Expression=expr,
                                  ArrayAssociation="Cell Data" if cells else "Point Data")


CASES = [
    # --- arrays: missing, wrongly typed, wrong number of components, cell vs point
    ("arrays", "missing extinction array",
     lambda ns: _init(ns, ns["PassArrays"](Input=_scene(ns), PointDataArrays=["Albedo"]),
                      ExtinctionArray=["POINTS", "Nothing"]),
     ["ExtinctionArray selects 'Nothing', which the input does not have", "point arrays: Albedo"]),
    ("arrays", "string array as extinction",
     lambda ns: _init(ns, ns["ProgrammableFilter"](Input=_scene(ns), Script="""
from vtkmodules.vtkCommonCore import vtkStringArray
inp = self.GetInputDataObject(0, 0); out = self.GetOutputDataObject(0); out.ShallowCopy(inp)
a = vtkStringArray(); a.SetName("Words"); a.SetNumberOfValues(inp.GetNumberOfPoints())
out.GetPointData().AddArray(a)
"""), ExtinctionArray=["POINTS", "Words"]),
     ["'Words'", "vtkStringArray", "numeric"]),
    ("arrays", "three-component extinction",
     lambda ns: _init(ns, ns["ProgrammableFilter"](Input=_scene(ns), Script="""
from vtkmodules.vtkCommonCore import vtkFloatArray
inp = self.GetInputDataObject(0, 0); out = self.GetOutputDataObject(0); out.ShallowCopy(inp)
a = vtkFloatArray(); a.SetName("Vec"); a.SetNumberOfComponents(3); a.SetNumberOfTuples(inp.GetNumberOfPoints())
a.Fill(0.5)
out.GetPointData().AddArray(a)
"""), ExtinctionArray=["POINTS", "Vec"]),
     ["'Vec'", "3 components", "must have 1"]),
    ("arrays", "albedo on cells, extinction on points",
     lambda ns: _init(ns, _calc(ns, _scene(ns), "CellAlbedo", "0.5 + 0*inputs[0].CellData['vtkValidPointMask']" ,
                                cells=True) if False else ns["PointDatatoCellData"](Input=_scene(ns), PassPointData=1),
                      ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1, AlbedoArray=["CELLS", "Albedo"]),
     ["AlbedoArray", "association of the extinction array"]),
    # --- values
    ("values", "NaN extinction",
     lambda ns: _init(ns, _calc(ns, _scene(ns), "Bad", "inputs[0].PointData['Extinction'] * float('nan')"),
                      ExtinctionArray=["POINTS", "Bad"]),
     ["extinction (sigma_t) at point", "nan"]),
    ("values", "negative extinction",
     lambda ns: _init(ns, _calc(ns, _scene(ns), "Bad", "inputs[0].PointData['Extinction'] - 1.0"),
                      ExtinctionArray=["POINTS", "Bad"]),
     ["extinction (sigma_t) at point", "-1", "finite and >= 0"]),
    ("values", "infinite extinction",
     lambda ns: _init(ns, _calc(ns, _scene(ns), "Bad", "inputs[0].PointData['Extinction'] + float('inf')"),
                      ExtinctionArray=["POINTS", "Bad"]),
     ["extinction (sigma_t) at point", "inf"]),
    ("values", "LightPower 1e300 (fluence beyond the float range)",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], LightPower=1e300),
     ["power is 1e+300", "LightPower", "float"]),
    ("values", "LightPower 1e-40 (fluence below the float range)",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], LightPower=1e-40),
     ["power is 1e-40", "LightPower"]),
    ("values", "scene Spacing 1e-300 (extinction overflows)",
     lambda ns: _scene(ns, Spacing=1e-300),
     ["Spacing is 1e-300", "float range"]),
    ("values", "albedo 1.5",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], Albedo=1.5),
     ["Albedo is 1.5", "[0, 1]"]),
    ("values", "albedo array with -0.2",
     lambda ns: _init(ns, _calc(ns, _scene(ns), "Alb", "inputs[0].PointData['Albedo'] - 1.17"),
                      ExtinctionArray=["POINTS", "Extinction"], UseAlbedoArray=1, AlbedoArray=["POINTS", "Alb"]),
     ["albedo at point", "[0, 1]"]),
    ("values", "|g| = 1",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], Anisotropy=1.0),
     ["Anisotropy is 1", "|g| < 1"]),
    ("values", "NaN light position",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], LightPosition=[float("nan"), 1.0, 1.0]),
     ["light 0 position[0] is nan"]),
    ("values", "NaN light power",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], LightPower=float("nan")),
     ["light 0 power is nan"]),
    # --- structure
    ("structure", "no lights",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], MainLight=0),
     ["no light"]),
    ("structure", "empty extent",
     lambda ns: _init(ns, ns["ExtractSubset"](Input=_scene(ns), VOI=[0, 11, 0, 11, 5, 4]),
                      ExtinctionArray=["POINTS", "Extinction"]),
     ["empty"]),
    ("structure", "negative spacing",
     lambda ns: _init(ns, ns["ChangeFile"](_scene(ns)) if False else ns["ProgrammableFilter"](Input=_scene(ns), Script="""
inp = self.GetInputDataObject(0, 0); out = self.GetOutputDataObject(0); out.ShallowCopy(inp)
out.SetSpacing(1.0, -1.0, 1.0)
"""), ExtinctionArray=["POINTS", "Extinction"]),
     ["spacing[1] is -1", "> 0"]),
    ("structure", "input is not image data",
     lambda ns: _init(ns, ns["Sphere"]()),
     ["vtkImageData"]),
    # --- properties
    ("properties", "NumberOfIterations -1",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      NumberOfIterations=-1),
     ["NumberOfIterations is -1"]),
    ("properties", "NumberOfIterations 1e9",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      NumberOfIterations=1000000000),
     ["NumberOfIterations is 1000000000"]),
    ("properties", "Tolerance -1e-3",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      Tolerance=-1e-3),
     ["Tolerance is -0.001"]),
    ("properties", "HaloExchangePeriod 0",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      HaloExchangePeriod=0),
     ["HaloExchangePeriod is 0"]),
    ("properties", "InScatterQuadrature 3",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      InScatterQuadrature=3),
     ["InScatterQuadrature is 3", "2 (Thick step)"]),
    ("properties", "StoppingTest 2",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      StoppingTest=2),
     ["StoppingTest is 2", "1 (Decades)"]),
    ("properties", "ViewDirection 0 0 0",
     lambda ns: ns["RTEVolumeRender"](Input=ns["RTEFCCIteration"](
         Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]), NumberOfIterations=2),
         ImageResolution=[16, 16], ViewDirection=[0.0, 0.0, 0.0]),
     ["ViewDirection is (0, 0, 0)", "non-zero"]),
    ("properties", "TimeLimit -1",
     lambda ns: ns["RTEFCCIteration"](Input=_init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"]),
                                      TimeLimit=-1.0),
     ["TimeLimit is -1 s", "finite and >= 0"]),
    ("properties", "OpticalDepthMethod 7",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], OpticalDepthMethod=7),
     ["OpticalDepthMethod is 7", "0 (Auto), 1 (Exact) or 2 (Propagated)"]),
    ("properties", "TransportCorrection 5",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], TransportCorrection=5),
     ["TransportCorrection is 5", "0 (Auto), 1 (Off) or 2 (On)"]),
    ("properties", "NearLightCells 5",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], NearLightCells=5),
     ["NearLightCells is 5", "-1 (off) to 4"]),
    # ParaView's server manager cuts a repeatable property to whole tuples; the plugin's
    # vtkSIRTECountedDoubleVectorProperty passes the count so that these are refused
    ("properties", "AdditionalLights with 7 values",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"],
                      AdditionalLights=[6.0, 6.0, 4.0, 1.0, 3.0, 3.0, 3.0]),
     ["AdditionalLights has 7 values", "1 light(s) and 3 value(s) left over"]),
    ("properties", "AdditionalLights with 3 values and no main light",
     lambda ns: _init(ns, _scene(ns), ExtinctionArray=["POINTS", "Extinction"], MainLight=0,
                      AdditionalLights=[6.0, 6.0, 4.0]),
     ["AdditionalLights has 3 values", "0 light(s) and 3 value(s) left over"]),
    # --- resources
    ("resources", "grid too large for the memory (RTE_MAX_MEMORY=1e6)",
     lambda ns: _init(ns, _scene(ns, Dimensions=[30, 30, 30]), ExtinctionArray=["POINTS", "Extinction"]),
     ["needs", "1000000 bytes", "available"]),
    ("resources", "RTEScene Dimensions 2000^3 (more than the memory)",
     lambda ns: _scene(ns, Dimensions=[2000, 2000, 2000]),
     ["Dimensions (2000, 2000, 2000) need", "GB", "available"]),
    ("resources", "RTE_MAX_MEMORY=lots (not a number of bytes)",
     lambda ns: (os.environ.__setitem__("RTE_MAX_MEMORY", "lots"),
                 _init(ns, _scene(ns, Dimensions=[12, 12, 8]), ExtinctionArray=["POINTS", "Extinction"]))[1],
     ["RTE_MAX_MEMORY is 'lots'", "positive number of bytes"]),
    ("resources", "RTE_MAX_MEMORY=-5",
     lambda ns: (os.environ.__setitem__("RTE_MAX_MEMORY", "-5"),
                 _init(ns, _scene(ns, Dimensions=[12, 12, 8]), ExtinctionArray=["POINTS", "Extinction"]))[1],
     ["RTE_MAX_MEMORY is '-5'"]),
]
