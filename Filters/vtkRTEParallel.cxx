#include "vtkRTEParallel.h"

#include "vtkAlgorithm.h"
#include "vtkCellData.h"
#include "vtkCommunicator.h"
#include "vtkDataSetAttributes.h"
#include "vtkExecutive.h"
#include "vtkExtentTranslator.h"
#include "vtkInformationKeyVectorKey.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationIntegerKey.h"
#include "vtkInformationIntegerRequestKey.h"
#include "vtkMPICommunicator.h"
#include "vtkMultiProcessController.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"

#include <algorithm>
#include <sstream>
#include <utility>

namespace rtevtk
{

int SlabLayout::LowerNeighbour(int r) const
{
  for (int q = r - 1; q >= 0; --q)
  {
    if (!this->Empty(q))
      return q;
  }
  return -1;
}

int SlabLayout::UpperNeighbour(int r) const
{
  for (int q = r + 1; q < this->ranks; ++q)
  {
    if (!this->Empty(q))
      return q;
  }
  return -1;
}

SlabLayout MakeSlabLayout(const int wholeExtent[6], Association association, int ranks)
{
  // The pieces of VTK's extent translator in z-slab mode, so that what the pipeline hands each
  // rank (its piece plus one ghost level) always covers the layers it stores. The translator
  // splits the cells; pieces share their boundary point layer, and with more pieces than cells
  // some pieces repeat a range: the first of them owns it, the others own nothing.
  SlabLayout l;
  l.ranks = std::max(1, ranks);
  l.layers = LatticeLayers(wholeExtent, association);
  l.zBegin.assign(l.ranks, 0);
  l.zEnd.assign(l.ranks, 0);
  const bool cells = association == Association::Cells && wholeExtent[5] > wholeExtent[4];
  vtkNew<vtkExtentTranslator> translator;
  int next = 0; // first lattice layer not yet owned
  int lastNonEmpty = -1;
  for (int r = 0; r < l.ranks; ++r)
  {
    int piece[6];
    int whole[6];
    std::copy(wholeExtent, wholeExtent + 6, whole);
    if (!translator->PieceToExtentThreadSafe(r, l.ranks, 0, whole, piece,
          vtkExtentTranslator::Z_SLAB_MODE, 0))
    {
      continue;
    }
    // the piece's cell layers [c0, c1) relative to the whole extent
    const int c0 = piece[4] - wholeExtent[4];
    const int c1 = std::max(c0 + 1, piece[5] - wholeExtent[4]);
    const int begin = std::max(c0, next);
    const int end = std::min(c1, l.layers);
    if (end > begin)
    {
      l.zBegin[r] = begin;
      l.zEnd[r] = end;
      next = end;
      lastNonEmpty = r;
    }
  }
  if (lastNonEmpty >= 0)
  {
    // the last point layer (cells: none left over) belongs to the last non-empty piece
    l.zEnd[lastNonEmpty] = l.layers;
  }
  (void)cells;
  return l;
}

vtkInformationIntegerKey* ParallelRanksKey()
{
  static vtkInformationIntegerKey* key =
    vtkInformationIntegerKey::MakeKey("RTE_PARALLEL_RANKS", "vtkRTEFCCIteration");
  return key;
}

bool MakeParallel(vtkInformation* outInfo, Parallel& p, std::string& message)
{
  p = Parallel();
  p.controller = vtkMultiProcessController::GetGlobalController();
  const int pieces = outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES())
    ? outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES())
    : 1;
  const int piece = outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER())
    ? outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER())
    : 0;
  const int procs = p.controller ? p.controller->GetNumberOfProcesses() : 1;
  if (pieces <= 1 && outInfo->Has(ParallelRanksKey()) && outInfo->Get(ParallelRanksKey()) > 1)
  {
    // asked by one of our filters downstream, which runs distributed
    const int ranks = outInfo->Get(ParallelRanksKey());
    if (ranks != procs)
    {
      message = "a distributed run over " + std::to_string(ranks) + " ranks on " +
        std::to_string(procs) + " processes";
      return false;
    }
    p.rank = p.controller->GetLocalProcessId();
    p.size = ranks;
    p.distributed = true;
    return true;
  }
  if (pieces <= 1)
  {
    // one piece: this process computes the whole grid on its own, with no communication
    return true;
  }
  if (pieces != procs || piece != p.controller->GetLocalProcessId())
  {
    message = "the pipeline asks for piece " + std::to_string(piece) + " of " +
      std::to_string(pieces) + " but this is process " +
      std::to_string(p.controller ? p.controller->GetLocalProcessId() : 0) + " of " +
      std::to_string(procs) + ": the solver needs one piece per process";
    return false;
  }
  p.rank = piece;
  p.size = pieces;
  p.distributed = true;
  return true;
}

int LatticeLayers(const int wholeExtent[6], Association association)
{
  const int points = wholeExtent[5] - wholeExtent[4] + 1;
  if (association == Association::Cells && points > 1)
  {
    return points - 1;
  }
  return points;
}

void SlabExtent(const int wholeExtent[6], Association association, int zBegin, int zEnd,
                bool ghosts, const SlabLayout& layout, int rank, int extent[6])
{
  for (int c = 0; c < 4; ++c)
  {
    extent[c] = wholeExtent[c];
  }
  if (zEnd <= zBegin)
  {
    // empty: an inverted extent
    extent[4] = wholeExtent[4];
    extent[5] = wholeExtent[4] - 1;
    return;
  }
  int lo = zBegin, hi = zEnd; // lattice layers [lo, hi)
  if (ghosts)
  {
    if (layout.LowerNeighbour(rank) >= 0)
      lo -= 1;
    if (layout.UpperNeighbour(rank) >= 0)
      hi += 1;
  }
  const bool cells = association == Association::Cells && wholeExtent[5] > wholeExtent[4];
  extent[4] = wholeExtent[4] + lo;
  extent[5] = wholeExtent[4] + hi - 1 + (cells ? 1 : 0);
}

void RequestSlab(vtkInformation* inInfo, const int extent[6], int ranks)
{
  // An extent request: the upstream produces exactly this slab (image sources and readers honour
  // UPDATE_EXTENT). A piece request would be re-split by the executive (producers of
  // sub-extents split the requested extent into pieces again; other producers give pieces
  // other than 0 nothing). Our own upstream filters learn that the run is distributed from
  // RTE_PARALLEL_RANKS.
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER(), 0);
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES(), 1);
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_GHOST_LEVELS(), 0);
  // (no UPDATE_SPLIT_MODE: with one piece nothing is split, and setting that key made the
  // executive re-run the upstream filter, InitialApproximation included, on every request)
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), const_cast<int*>(extent), 6);
  if (ranks > 1)
  {
    inInfo->Set(ParallelRanksKey(), ranks);
  }
  else
  {
    inInfo->Remove(ParallelRanksKey());
  }
}

bool AgreeAll(const Parallel& p, bool ok)
{
  if (!p.distributed || !p.controller)
  {
    return ok;
  }
  int mine = ok ? 1 : 0, all = 0;
  p.controller->AllReduce(&mine, &all, 1, vtkCommunicator::MIN_OP);
  return all == 1;
}

void MarkSlabGhosts(vtkImageData* image, const int wholeExtent[6], Association association,
                    int zBegin, int zEnd)
{
  const int* ext = image->GetExtent();
  image->GetPointData()->RemoveArray(vtkDataSetAttributes::GhostArrayName());
  image->GetCellData()->RemoveArray(vtkDataSetAttributes::GhostArrayName());
  if (ext[5] < ext[4])
  {
    return;
  }
  const bool cells = association == Association::Cells && wholeExtent[5] > wholeExtent[4];
  const int nx = ext[1] - ext[0] + 1, ny = ext[3] - ext[2] + 1, nz = ext[5] - ext[4] + 1;
  // owned point layers (extent z) and owned cell layers (cell z index from the extent's start)
  int pointLo, pointHi, cellLo, cellHi;
  if (cells)
  {
    cellLo = wholeExtent[4] + zBegin;
    cellHi = wholeExtent[4] + zEnd; // cells [cellLo, cellHi)
    pointLo = cellLo;
    pointHi = cellHi + 1;
  }
  else
  {
    pointLo = wholeExtent[4] + zBegin;
    pointHi = wholeExtent[4] + zEnd; // points [pointLo, pointHi)
    cellLo = pointLo;
    cellHi = pointHi; // cells starting at an owned point layer, but for the last layer
  }
  vtkNew<vtkUnsignedCharArray> pg;
  pg->SetName(vtkDataSetAttributes::GhostArrayName());
  pg->SetNumberOfTuples(static_cast<vtkIdType>(nx) * ny * nz);
  for (int k = 0; k < nz; ++k)
  {
    const int z = ext[4] + k;
    const unsigned char v = (z >= pointLo && z < pointHi) ? 0 : vtkDataSetAttributes::DUPLICATEPOINT;
    for (vtkIdType q = 0; q < static_cast<vtkIdType>(nx) * ny; ++q)
    {
      pg->SetValue(static_cast<vtkIdType>(k) * nx * ny + q, v);
    }
  }
  image->GetPointData()->AddArray(pg);
  const int cx = std::max(1, nx - 1), cy = std::max(1, ny - 1), cz = std::max(1, nz - 1);
  vtkNew<vtkUnsignedCharArray> cg;
  cg->SetName(vtkDataSetAttributes::GhostArrayName());
  cg->SetNumberOfTuples(image->GetNumberOfCells());
  if (image->GetNumberOfCells() == static_cast<vtkIdType>(cx) * cy * cz)
  {
    for (int k = 0; k < cz; ++k)
    {
      const int z = ext[4] + k;
      const unsigned char v = (z >= cellLo && z < cellHi) ? 0 : vtkDataSetAttributes::DUPLICATECELL;
      for (vtkIdType q = 0; q < static_cast<vtkIdType>(cx) * cy; ++q)
      {
        cg->SetValue(static_cast<vtkIdType>(k) * cx * cy + q, v);
      }
    }
    image->GetCellData()->AddArray(cg);
  }
}

vtkInformationIntegerKey* LatticeAssociationKey()
{
  static vtkInformationIntegerKey* key =
    vtkInformationIntegerKey::MakeKey("RTE_LATTICE_ASSOCIATION", "vtkRTEInitialApproximation");
  return key;
}

std::string FailureMessage(const Parallel& p, bool ok, const std::string& message, bool secondary)
{
  const std::string unknown = "another rank failed (see its error); stopping on every rank";
  if (!p.distributed || !p.controller || p.size < 2)
  {
    return ok ? unknown : message;
  }
  // every rank's entry: one kind character ('0' ok, '1' failed because another did, '2' failed)
  // followed by its message
  std::string mine(1, ok ? '0' : (secondary ? '1' : '2'));
  if (!ok)
  {
    mine += message;
  }
  std::vector<vtkIdType> lengths(p.size), offsets(p.size);
  vtkIdType length = static_cast<vtkIdType>(mine.size());
  if (!p.controller->AllGather(&length, lengths.data(), 1))
  {
    return ok ? unknown : message;
  }
  vtkIdType total = 0;
  for (int r = 0; r < p.size; ++r)
  {
    offsets[r] = total;
    total += lengths[r];
  }
  std::vector<char> all(static_cast<std::size_t>(total) + 1, '\0');
  if (!p.controller->AllGatherV(mine.data(), all.data(), length, lengths.data(), offsets.data()))
  {
    return ok ? unknown : message;
  }
  // the failing ranks' messages, the primary ones if any, ranks of equal messages together
  std::vector<std::pair<std::string, std::vector<int>>> groups;
  for (char wanted : { '2', '1' })
  {
    for (int r = 0; r < p.size; ++r)
    {
      if (lengths[r] < 1 || all[offsets[r]] != wanted)
      {
        continue;
      }
      const std::string text(all.data() + offsets[r] + 1, static_cast<std::size_t>(lengths[r] - 1));
      auto g = std::find_if(groups.begin(), groups.end(),
        [&](const std::pair<std::string, std::vector<int>>& e) { return e.first == text; });
      if (g == groups.end())
      {
        groups.emplace_back(text, std::vector<int>{ r });
      }
      else
      {
        g->second.push_back(r);
      }
    }
    if (!groups.empty())
    {
      break;
    }
  }
  if (groups.empty())
  {
    return ok ? unknown : message;
  }
  std::ostringstream out;
  for (std::size_t i = 0; i < groups.size(); ++i)
  {
    const std::vector<int>& ranks = groups[i].second;
    out << (i ? "; " : "") << (ranks.size() > 1 ? "ranks " : "rank ");
    for (std::size_t k = 0; k < ranks.size(); ++k)
    {
      out << (k ? ", " : "") << ranks[k];
    }
    out << " of " << p.size << ": " << groups[i].first;
  }
  return out.str();
}

bool MakeSlabContext(vtkInformation* inInfo, vtkInformation* outInfo, Association association,
                     SlabContext& c, std::string& message)
{
  if (!MakeParallel(outInfo, c.parallel, message))
  {
    return false;
  }
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), c.wholeExtent);
  c.layout = MakeSlabLayout(c.wholeExtent, association, c.parallel.size);
  const int r = c.parallel.rank;
  c.owned.zBegin = c.layout.zBegin[r];
  c.owned.zEnd = c.layout.zEnd[r];
  SlabExtent(c.wholeExtent, association, c.owned.zBegin, c.owned.zEnd, true, c.layout, r,
             c.storedExtent);
  return true;
}

void RequestLatticeSlab(vtkInformation* request, vtkInformation* inInfo, vtkInformation* outInfo,
                        Association association)
{
  // RTE_PARALLEL_RANKS must travel through the filters ParaView puts between proxies
  request->AppendUnique(vtkExecutive::KEYS_TO_COPY(), ParallelRanksKey());
  SlabContext c;
  std::string message;
  if (!MakeSlabContext(inInfo, outInfo, association, c, message) || !c.parallel.distributed)
  {
    // one piece (or a problem RequestData reports): the whole extent
    int whole[6];
    inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
    RequestSlab(inInfo, whole, 1);
    return;
  }
  RequestSlab(inInfo, c.storedExtent, c.parallel.size);
}

bool CropToStored(vtkImageData* image, const SlabContext& c, std::string& message)
{
  const int* ext = image->GetExtent();
  const int* want = c.storedExtent;
  if (want[5] < want[4])
  {
    // nothing stored here: an empty image that keeps the geometry and the field data
    double origin[3], spacing[3];
    image->GetOrigin(origin);
    image->GetSpacing(spacing);
    vtkNew<vtkFieldData> fd;
    fd->ShallowCopy(image->GetFieldData());
    image->Initialize();
    image->SetOrigin(origin);
    image->SetSpacing(spacing);
    image->SetExtent(want[0], want[1], want[2], want[3], want[4], want[5]);
    image->GetFieldData()->ShallowCopy(fd);
    return true;
  }
  if (ext[1] < ext[0] || ext[3] < ext[2] || ext[5] < ext[4] || image->GetNumberOfPoints() == 0)
  {
    message = "the input image is empty (extent [" + std::to_string(ext[0]) + " " +
      std::to_string(ext[1]) + " " + std::to_string(ext[2]) + " " + std::to_string(ext[3]) + " " +
      std::to_string(ext[4]) + " " + std::to_string(ext[5]) + "]): there is no medium to solve";
    return false;
  }
  for (int a = 0; a < 3; ++a)
  {
    if (ext[2 * a] > want[2 * a] || ext[2 * a + 1] < want[2 * a + 1])
    {
      message = "the input holds extent [" + std::to_string(ext[0]) + " " + std::to_string(ext[1]) +
        " " + std::to_string(ext[2]) + " " + std::to_string(ext[3]) + " " +
        std::to_string(ext[4]) + " " + std::to_string(ext[5]) + "] but this rank needs [" +
        std::to_string(want[0]) + " " + std::to_string(want[1]) + " " + std::to_string(want[2]) +
        " " + std::to_string(want[3]) + " " + std::to_string(want[4]) + " " +
        std::to_string(want[5]) + "]: the upstream filter cannot produce the requested slab";
      return false;
    }
  }
  bool same = true;
  for (int c6 = 0; c6 < 6; ++c6)
  {
    same = same && ext[c6] == want[c6];
  }
  if (!same)
  {
    image->Crop(want);
  }
  return true;
}

Association InputLatticeAssociation(vtkInformation* inInfo)
{
  return inInfo && inInfo->Has(LatticeAssociationKey()) &&
      inInfo->Get(LatticeAssociationKey()) == static_cast<int>(Association::Cells)
    ? Association::Cells
    : Association::Points;
}

void PassLatticeAssociation(vtkInformation* inInfo, vtkInformation* outInfo)
{
  outInfo->Set(LatticeAssociationKey(), static_cast<int>(InputLatticeAssociation(inInfo)));
}

bool PrepareSolution(vtkInformation* inInfo, vtkInformation* outInfo, vtkImageData* image,
                     int backendKind, SlabContext& slab, Association& association,
                     rte::Scene& scene, rte::Problem& problem,
                     std::unique_ptr<rte::Backend>& backend, std::string& note,
                     std::string& message, bool transportMedium)
{
  if (backendKind < 0 || backendKind > 3)
  {
    message = "Backend is " + std::to_string(backendKind) +
      ": it must be 0 (Auto), 1 (CPU), 2 (OpenCL) or 3 (CUDA)";
    return false;
  }
  association = InputLatticeAssociation(inInfo);
  if (!MakeSlabContext(inInfo, outInfo, association, slab, message) ||
    !CropToStored(image, slab, message))
  {
    return false;
  }
  const bool empty = slab.storedExtent[5] < slab.storedExtent[4];
  if (!empty)
  {
    Association found;
    if (!FindSolutionAssociation(image, found, message))
    {
      return false;
    }
    association = found;
  }
  if (!empty && !SceneFromSolution(image, slab.wholeExtent, association, scene, message, transportMedium))
  {
    return false;
  }
  if (empty)
  {
    // nothing stored here, but the geometry and lights keep every rank's run in step
    if (!LatticeGeometry(image, slab.wholeExtent, association, scene.grid, message) ||
      !ReadLights(image->GetFieldData(), scene.lights, message))
    {
      scene.grid.dims = { { slab.wholeExtent[1] - slab.wholeExtent[0] + 1,
        slab.wholeExtent[3] - slab.wholeExtent[2] + 1, slab.layout.layers } };
      if (scene.lights.empty())
      {
        scene.lights.push_back(rte::PointLight());
      }
      message.clear();
    }
    scene.medium.firstLayer = slab.owned.zBegin;
  }
  rte::Status st = rte::ValidateScene(scene);
  if (st)
  {
    st = rte::MakeProblem(scene, slab.owned, problem);
  }
  if (!st)
  {
    message = st.message;
    return false;
  }
  backend = MakeBackend(backendKind, note);
  if (!backend)
  {
    message = "No backend could be created: " + note;
    return false;
  }
  return true;
}

// ---------------------------------------------------------------- communicator
ControllerCommunicator::ControllerCommunicator(const Parallel& parallel, const SlabLayout& layout)
  : P(parallel)
  , Layout(layout)
{
}

bool ControllerCommunicator::AllReduceSum(double* values, int count)
{
  if (!this->P.distributed)
    return true;
  std::vector<double> in(values, values + count);
  return this->P.controller->AllReduce(in.data(), values, count, vtkCommunicator::SUM_OP) != 0;
}

bool ControllerCommunicator::AllAgree(bool ok)
{
  return AgreeAll(this->P, ok);
}

namespace
{
constexpr int kTagUp = 7701;   // data travelling to the upper slab
constexpr int kTagDown = 7702; // data travelling to the lower slab
}

bool ControllerCommunicator::ExchangeLayers(const std::vector<float>& toLower,
                                            const std::vector<float>& toUpper,
                                            std::vector<float>& fromLower,
                                            std::vector<float>& fromUpper, bool hasLower,
                                            bool hasUpper)
{
  if (!this->P.distributed)
    return true;
  const int lower = hasLower ? this->Layout.LowerNeighbour(this->P.rank) : -1;
  const int upper = hasUpper ? this->Layout.UpperNeighbour(this->P.rank) : -1;
  if (lower >= 0)
    fromLower.resize(toLower.size());
  if (upper >= 0)
    fromUpper.resize(toUpper.size());
  vtkMPICommunicator* mpi = vtkMPICommunicator::SafeDownCast(this->P.controller->GetCommunicator());
  if (mpi)
  {
    vtkMPICommunicator::Request req[4];
    int n = 0;
    bool ok = true;
    if (lower >= 0)
    {
      ok &= mpi->NoBlockReceive(fromLower.data(), static_cast<int>(fromLower.size()), lower, kTagUp, req[n++]) != 0;
      ok &= mpi->NoBlockSend(toLower.data(), static_cast<int>(toLower.size()), lower, kTagDown, req[n++]) != 0;
    }
    if (upper >= 0)
    {
      ok &= mpi->NoBlockReceive(fromUpper.data(), static_cast<int>(fromUpper.size()), upper, kTagDown, req[n++]) != 0;
      ok &= mpi->NoBlockSend(toUpper.data(), static_cast<int>(toUpper.size()), upper, kTagUp, req[n++]) != 0;
    }
    if (n > 0)
      ok &= mpi->WaitAll(n, req) != 0;
    return ok;
  }
  // other controllers: blocking, ordered so that nobody waits on a send (up first, then down)
  bool ok = true;
  if (upper >= 0)
    ok &= this->P.controller->Send(toUpper.data(), static_cast<vtkIdType>(toUpper.size()), upper, kTagUp) != 0;
  if (lower >= 0)
    ok &= this->P.controller->Receive(fromLower.data(), static_cast<vtkIdType>(fromLower.size()), lower, kTagUp) != 0;
  if (lower >= 0)
    ok &= this->P.controller->Send(toLower.data(), static_cast<vtkIdType>(toLower.size()), lower, kTagDown) != 0;
  if (upper >= 0)
    ok &= this->P.controller->Receive(fromUpper.data(), static_cast<vtkIdType>(fromUpper.size()), upper, kTagDown) != 0;
  return ok;
}

bool ControllerCommunicator::AllGather(const std::vector<float>& local, std::vector<float>& all)
{
  if (!this->P.distributed)
  {
    all = local;
    return true;
  }
  std::vector<vtkIdType> lengths(this->P.size), offsets(this->P.size);
  vtkIdType mine = static_cast<vtkIdType>(local.size());
  this->P.controller->AllGather(&mine, lengths.data(), 1);
  vtkIdType total = 0;
  for (int r = 0; r < this->P.size; ++r)
  {
    offsets[r] = total;
    total += lengths[r];
  }
  all.resize(static_cast<std::size_t>(total));
  const float dummy = 0.0f;
  return this->P.controller->AllGatherV(local.empty() ? &dummy : local.data(), all.data(), mine,
           lengths.data(), offsets.data()) != 0;
}

bool AgreeOrReportInputError(vtkAlgorithm* algorithm, const Parallel& parallel, bool ok,
                             const std::string& message)
{
  if (AgreeAll(parallel, ok))
    return true;
  const std::string text = FailureMessage(parallel, ok, message);
  if (FirstReport(algorithm, text))
    vtkErrorWithObjectMacro(algorithm, << text);
  return false;
}

void WarnIfBackendDiffers(vtkAlgorithm* algorithm, int requested, const rte::Backend& backend,
                          const std::string& note)
{
  if (requested != 0 && backend.Kind() != static_cast<rte::BackendKind>(requested))
    vtkWarningWithObjectMacro(algorithm, << note);
}

} // namespace rtevtk
