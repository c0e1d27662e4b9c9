#include "vtkRTECompositing.h"

#include "vtkMultiProcessController.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace rtevtk
{

std::vector<int> SlabVisibilityOrder(const std::vector<float>& zLo, const std::vector<float>& zHi,
                                     bool parallel, float eyeZ, float forwardZ)
{
  const int n = static_cast<int>(zLo.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::vector<float> key(n);
  for (int r = 0; r < n; ++r)
  {
    if (parallel)
    {
      // looking up (+z): the lowest slab is in front
      const float centre = 0.5f * (std::max(zLo[r], -1e30f) + std::min(zHi[r], 1e30f));
      key[r] = forwardZ >= 0.0f ? centre : -centre;
    }
    else
    {
      key[r] = eyeZ < zLo[r] ? zLo[r] - eyeZ : (eyeZ >= zHi[r] ? eyeZ - zHi[r] : 0.0f);
    }
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
  return order;
}

namespace
{
ImageCompositor registeredCompositor = nullptr;
const char* registeredName = "VTK gather";
int gatherScopes = 0; // open GatherCompositingScopes
constexpr int kTagImage = 58231;
} // namespace

void SetImageCompositor(ImageCompositor compositor, const char* name)
{
  registeredCompositor = compositor;
  registeredName = compositor && name ? name : "VTK gather";
}

const char* ImageCompositorName()
{
  return gatherScopes > 0 ? "VTK gather" : registeredName;
}

GatherCompositingScope::GatherCompositingScope()
{
  ++gatherScopes;
}

GatherCompositingScope::~GatherCompositingScope()
{
  --gatherScopes;
}

bool CompositeImages(const Parallel& parallel, const std::vector<int>& order, int width,
                     int height, std::vector<float>& radiance, std::vector<float>& opacity,
                     std::string& message)
{
  if (!parallel.distributed)
  {
    return true;
  }
  if (registeredCompositor && gatherScopes == 0)
  {
    return registeredCompositor(
      parallel.controller, order, width, height, radiance, opacity, message);
  }
  return GatherCompositeImages(parallel, order, width, height, radiance, opacity, message);
}

bool GatherCompositeImages(const Parallel& parallel, const std::vector<int>& order, int width,
                           int height, std::vector<float>& radiance, std::vector<float>& opacity,
                           std::string& message)
{
  if (!parallel.distributed)
  {
    return true;
  }
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  if (static_cast<int>(order.size()) != parallel.size || radiance.size() != pixels ||
    opacity.size() != pixels)
  {
    message = "image compositing: " + std::to_string(order.size()) + " ranks in the order for " +
      std::to_string(parallel.size) + " ranks, or an image of the wrong size";
    return false;
  }
  // one buffer per rank image: radiance then opacity (premultiplied)
  std::vector<float> mine(2 * pixels);
  std::copy(radiance.begin(), radiance.end(), mine.begin());
  std::copy(opacity.begin(), opacity.end(), mine.begin() + static_cast<std::ptrdiff_t>(pixels));
  const vtkIdType length = static_cast<vtkIdType>(mine.size());
  if (parallel.rank != 0)
  {
    if (!parallel.controller->Send(mine.data(), length, 0, kTagImage))
    {
      message = "image compositing: rank " + std::to_string(parallel.rank) +
        " could not send its image to rank 0";
      return false;
    }
    return true;
  }
  // rank 0: front to back, "over" with premultiplied radiance
  std::vector<float> accRadiance(pixels, 0.0f), accOpacity(pixels, 0.0f), other(2 * pixels);
  bool ok = true;
  for (int r : order)
  {
    const float* img = mine.data();
    if (r != 0)
    {
      if (!parallel.controller->Receive(other.data(), length, r, kTagImage))
      {
        message = "image compositing: rank 0 could not receive the image of rank " +
          std::to_string(r);
        ok = false; // keep receiving the others' images, so that no rank is left sending
        continue;
      }
      img = other.data();
    }
    for (std::size_t i = 0; i < pixels; ++i)
    {
      const float t = 1.0f - accOpacity[i];
      accRadiance[i] += t * img[i];
      accOpacity[i] += t * img[pixels + i];
    }
  }
  radiance.swap(accRadiance);
  opacity.swap(accOpacity);
  return ok;
}

} // namespace rtevtk
