// vtkRTEAdapter -- conversions between vtkImageData and the solver core's types, shared by the
// filters of this module. Private to the module (not wrapped, not installed). No physics here.
#ifndef vtkRTEAdapter_h
#define vtkRTEAdapter_h

#include "rte/Backend.h"
#include "rte/Problem.h"
#include "rte/Stages.h"
#include "vtkRTEStageListener.h"

#include <string>
#include <vector>

class vtkAlgorithm;
class vtkInformationVector;
class vtkDataArray;
class vtkDataSetAttributes;
class vtkFieldData;
class vtkImageData;
class vtkInformation;
class vtkMultiProcessController;

namespace rtevtk
{

// Array names that flow between the filters.
extern const char* const kMediumExtinction; // sigma_t as solved (1/world unit)
extern const char* const kMediumAlbedo;
extern const char* const kMediumAnisotropy;
// the transport-corrected medium (InitialApproximation's TransportCorrection; g 0 there)
extern const char* const kTransportExtinction;
extern const char* const kTransportAlbedo;
extern const char* const kDirectFluence;
extern const char* const kOpticalDepth;  // one component per light
extern const char* const kSource;        // 12 components: Q
extern const char* const kMediaRadiance; // 12 components: L_m
extern const char* const kMediaFluence;
extern const char* const kDiffusionFluence;
extern const char* const kNearLightFluence; // near-light scattering: the once-scattered fluence
extern const char* const kTotalFluence;
extern const char* const kLightPositions; // field data, 3 components per light
extern const char* const kLightPowers;    // field data

// Where the solver lattice lives: on the image points, or on the cell centres.
enum class Association
{
  Points = 0,
  Cells = 1
};

// Geometry of the lattice for an image and association, for the whole extent `wholeExtent`.
// Fails (message set) for oriented images.
bool LatticeGeometry(vtkImageData* image, const int wholeExtent[6], Association association,
                     rte::GridGeometry& grid, std::string& message);

// The slab of the lattice this process holds: global z layers of the local extent.
rte::Slab LocalSlab(vtkImageData* image, const int wholeExtent[6], Association association);

// Attributes (point or cell data) of an association.
vtkDataSetAttributes* Attributes(vtkImageData* image, Association association);

// All values of `array` (tuple-major, any number of components) as floats into `out`, divided
// by `divide`; through vtkArrayDispatch (no virtual call per value). `out` holds
// tuples x components values; the caller checks the shape.
void CopyValues(vtkDataArray* array, float* out, double divide = 1.0);
// The array `name` of `attr` as floats divided by `divide` when it holds one component for each
// of `n` points (an optional input such as DiffusionFluence or NearLightFluence); else empty.
std::vector<float> OptionalScalars(vtkDataSetAttributes* attr, const char* name, std::size_t n,
                                   double divide = 1.0);

// Copy a 1-component numeric array to float, checking its size and component count.
bool ToFloat(vtkDataArray* array, const char* what, std::size_t expected,
             std::vector<float>& out, std::string& message);

// Number of lattice points of the image for the association (local extent).
std::size_t LocalPointCount(vtkImageData* image, Association association);

// Add a float array (or a double one if the values, times scale, leave the float range) of
// `components` components from solver-unit values times `scale`.
void AddArray(vtkDataSetAttributes* attributes, const char* name, const float* values,
              std::size_t tuples, int components, double scale);
// Same from a direction-major RadianceField (12 components per point).
void AddRadianceArray(vtkDataSetAttributes* attributes, const char* name,
                      const rte::RadianceField& field, std::size_t firstPoint,
                      std::size_t tuples, double scale);

// Read a 12-component array back to solver units (divided by scale), direction-major.
bool ReadRadianceArray(vtkDataSetAttributes* attributes, const char* name, double scale,
                       rte::RadianceField& field, std::string& message);

// Lights stored in field data by InitialApproximation.
void WriteLights(vtkFieldData* fd, const std::vector<rte::PointLight>& lights);
bool ReadLights(vtkFieldData* fd, std::vector<rte::PointLight>& lights, std::string& message);

// Which association holds the solution arrays (the one with MediumExtinction).
bool FindSolutionAssociation(vtkImageData* image, Association& association,
                             std::string& message);

// Rebuild the solver scene from the arrays InitialApproximation wrote. With `transportMedium`
// (FCCIteration) the transport-corrected medium where InitialApproximation wrote one, else the
// medium as given (the render's: the real phase function).
bool SceneFromSolution(vtkImageData* image, const int wholeExtent[6], Association association,
                       rte::Scene& scene, std::string& message, bool transportMedium = false);

// The array a filter reads when its array property names none (for example a Python script
// that creates the filter before its input has been updated): the first of `names` found in
// the point data, then in the cell data. Sets the association found.
vtkDataArray* FindArrayByName(vtkImageData* image, const std::vector<std::string>& names,
                              int& association);
// "point arrays: a, b; cell arrays: c" for error messages.
std::string DescribeArrays(vtkImageData* image);

// A number for messages: integers as integers, others with up to 9 significant digits
// ("1.5", "1e-30", "nan", "inf").
std::string Num(double value);

// Field-data helpers.
void SetFieldValue(vtkFieldData* fd, const char* name, double value);
void SetFieldString(vtkFieldData* fd, const char* name, const std::string& value);

// Create the backend a filter asks for; the note says what was taken (log and field data).
std::unique_ptr<rte::Backend> MakeBackend(int requested, std::string& note);

// A progress callback that forwards to the algorithm's progress and honours abort: the
// algorithm's (or an upstream one's) AbortExecute flag through vtkAlgorithm::CheckAbort, and a
// SIGINT caught by an InterruptScope.
rte::ProgressFunction MakeProgress(vtkAlgorithm* algorithm, double begin, double end,
                                   const char* text);

// For the duration of a filter's RequestData: SIGINT (Ctrl-C in the terminal of pvbatch,
// pvpython or the GUI) no longer ends the process at once but stops the running stage at its
// next progress check (within a second: the backends check between batches of layers, rows or
// sweeps), which then fails as aborted; the stage runs again once a property or its input
// changes (the abort is the filter's own: no AbortExecute flag is left set). On leaving, the
// previous handler is restored and, if a SIGINT came, the signal is raised again, so that what
// it would have done happens now that the filter has returned: pvbatch and pvpython leave
// SIGINT at its default, which ends the process; a script that installs Python's handler
// (signal.signal(signal.SIGINT, signal.default_int_handler)) gets a KeyboardInterrupt.
class InterruptScope
{
public:
  InterruptScope();
  ~InterruptScope();
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;
  // Whether a SIGINT came, or RequestStop was called (vtkRTEStageListener.h), while a scope was
  // open.
  static bool Requested();
  // Tell the application's StageListener (vtkRTEStageListener.h) that the stage is at a
  // progress check; MakeProgress's callbacks call it.
  static void Progress();

private:
  bool Installed = false;
};

// Reports a filter's input error once. VTK runs a failed filter again each time the same
// unchanged output is asked for (in the GUI: Apply, the representation and the data
// information; in pvbatch: UpdatePipeline, Show, Fetch), so one bad value printed its message
// three to five times. FirstReport says whether `text` is new for the state of the filter and
// everything upstream (their modification times): a repeat still fails, only its message is
// left out (VTK's
// own "returned failure" line still comes each time). Only for failures that an unchanged
// request repeats exactly (bad input, bad properties), not for aborts or resources.
// ClearReport forgets the filter's last message (call it when the filter succeeds).
bool FirstReport(vtkAlgorithm* algorithm, const std::string& text);
void ClearReport(vtkAlgorithm* algorithm);

} // namespace rtevtk

#endif
