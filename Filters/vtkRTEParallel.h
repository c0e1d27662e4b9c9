// vtkRTEParallel -- the slab decomposition and the communication of a distributed run, over
// ParaView's vtkMultiProcessController (MPI underneath in pvbatch and pvserver). Private to the
// module. One rank (or a builtin session) takes the same code path with no communication.
#ifndef vtkRTEParallel_h
#define vtkRTEParallel_h

#include "vtkRTEAdapter.h"

#include "rte/Stages.h"

#include <string>
#include <vector>

class vtkImageData;
class vtkInformation;
class vtkMultiProcessController;
class vtkInformationIntegerKey;

namespace rtevtk
{

// Lattice layers [zBegin, zEnd) owned by each rank: contiguous slabs in rank order following
// VTK's z-slab pieces; ranks beyond the number of layers own none.
struct SlabLayout
{
  int ranks = 1;
  int layers = 0; // lattice layers of the whole grid
  std::vector<int> zBegin, zEnd;

  bool Empty(int r) const { return zEnd[r] <= zBegin[r]; }
  // The nearest rank below / above r that owns layers, or -1.
  int LowerNeighbour(int r) const;
  int UpperNeighbour(int r) const;
};
SlabLayout MakeSlabLayout(const int wholeExtent[6], Association association, int ranks);

// The parallel context of a filter's execution: the global controller, and whether this
// execution is distributed (the pipeline asked for more than one piece).
struct Parallel
{
  vtkMultiProcessController* controller = nullptr;
  int rank = 0;
  int size = 1;
  bool distributed = false;
};
// From the output information's UPDATE_PIECE_NUMBER / UPDATE_NUMBER_OF_PIECES. Fails (message
// set) when the pieces do not match the processes.
bool MakeParallel(vtkInformation* outInfo, Parallel& parallel, std::string& message);

// Number of lattice layers along z of a whole extent for an association.
int LatticeLayers(const int wholeExtent[6], Association association);

// The image extent (point indices) holding lattice layers [zBegin, zEnd) and, when `ghosts`,
// one ghost layer towards each existing neighbour, for an association.
void SlabExtent(const int wholeExtent[6], Association association, int zBegin, int zEnd,
                bool ghosts, const SlabLayout& layout, int rank, int extent[6]);

// Request that extent from upstream (RequestUpdateExtent) as an extent, telling our upstream
// filters the number of ranks of a distributed run (> 1).
void RequestSlab(vtkInformation* inInfo, const int extent[6], int ranks);

// Every rank's `ok` combined: false on all ranks if it is false on any. On one rank, `ok`.
bool AgreeAll(const Parallel& parallel, bool ok);

// Mark the layers of `image` outside [zBegin, zEnd) (lattice layers) as ghosts in a
// vtkGhostType array (DUPLICATEPOINT / DUPLICATECELL), replacing the one the pipeline made for
// blocks.
void MarkSlabGhosts(vtkImageData* image, const int wholeExtent[6], Association association,
                    int zBegin, int zEnd);

// Everything a filter needs to know about its part of the lattice.
struct SlabContext
{
  Parallel parallel;
  SlabLayout layout;
  rte::Slab owned;        // lattice layers this rank owns
  int wholeExtent[6];     // of the input
  int storedExtent[6];    // image extent of the owned layers and their ghosts
};
bool MakeSlabContext(vtkInformation* inInfo, vtkInformation* outInfo, Association association,
                     SlabContext& context, std::string& message);

// RequestUpdateExtent of every filter: the slab and its ghost layers (or the whole extent).
void RequestLatticeSlab(vtkInformation* request, vtkInformation* inInfo, vtkInformation* outInfo,
                        Association association);

// Crop a copy of the input to the stored extent (the upstream may have produced more than was
// requested); fails when the input does not cover it.
bool CropToStored(vtkImageData* image, const SlabContext& context, std::string& message);

// The lattice association travels down the pipeline in the information (set by
// InitialApproximation, copied by the other filters), so that RequestUpdateExtent knows it.
vtkInformationIntegerKey* LatticeAssociationKey();

// FCCIteration and VolumeRender: this rank's slab of the solution InitialApproximation wrote
// (`image` is a copy of the input, cropped here to the stored extent), as a scene and a
// problem, and the backend. Returns false with `message` set; the caller agrees across ranks.
// `transportMedium`: the transport-corrected medium where there is one (SceneFromSolution).
bool PrepareSolution(vtkInformation* inInfo, vtkInformation* outInfo, vtkImageData* image,
                     int backendKind, SlabContext& slab, Association& association,
                     rte::Scene& scene, rte::Problem& problem,
                     std::unique_ptr<rte::Backend>& backend, std::string& note,
                     std::string& message, bool transportMedium = false);

// Copy the lattice association key from input to output information.
void PassLatticeAssociation(vtkInformation* inInfo, vtkInformation* outInfo);
Association InputLatticeAssociation(vtkInformation* inInfo);

// The message to report after AgreeAll returned false, on every rank: the failing ranks' own
// messages, gathered from all ranks (a collective call: every rank makes it), each naming its
// rank ("rank 1 of 2: ..."; ranks with the same message are named together), so that rank 0,
// whose errors a pvserver client sees, reports what actually failed. `ok` and `message` are
// this rank's; `secondary`: this rank failed only because another did (its message says so,
// and is shown only when no rank has a message of its own). One rank: `message`.
std::string FailureMessage(const Parallel& parallel, bool ok, const std::string& message,
                           bool secondary = false);

// A stage's input check on all ranks: AgreeAll, and on failure the gathered FailureMessage
// reported through the algorithm's error output once per change (FirstReport: VTK runs a failed
// filter again for every request of its unchanged output). Returns the combined `ok`.
bool AgreeOrReportInputError(vtkAlgorithm* algorithm, const Parallel& parallel, bool ok,
                             const std::string& message);

// The warning that a requested backend is not available and another one runs instead.
void WarnIfBackendDiffers(vtkAlgorithm* algorithm, int requested, const rte::Backend& backend,
                          const std::string& note);

// rte::Communicator over the controller: sums, agreement and the halo exchange with the
// neighbouring non-empty slabs (non-blocking sends and receives under MPI).
class ControllerCommunicator : public rte::Communicator
{
public:
  ControllerCommunicator(const Parallel& parallel, const SlabLayout& layout);
  int Rank() const override { return this->P.rank; }
  int Size() const override { return this->P.size; }
  bool AllReduceSum(double* values, int count) override;
  bool AllAgree(bool ok) override;
  bool ExchangeLayers(const std::vector<float>& toLower, const std::vector<float>& toUpper,
                      std::vector<float>& fromLower, std::vector<float>& fromUpper,
                      bool hasLower, bool hasUpper) override;
  // Gather each rank's float values in rank order on every rank.
  bool AllGather(const std::vector<float>& local, std::vector<float>& all);

private:
  Parallel P;
  SlabLayout Layout;
};

} // namespace rtevtk

#endif
