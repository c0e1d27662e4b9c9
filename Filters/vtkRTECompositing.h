// vtkRTECompositing -- composite the ranks' partial images of VolumeRender in visibility order.
// VTK only: the plugin registers ParaView's IceT (Plugin/Compositing/); without it (the filters
// used from plain VTK) rank 0 gathers and blends the images itself. Private to the module.
#ifndef vtkRTECompositing_h
#define vtkRTECompositing_h

#include "vtkRTEImageCompositor.h"
#include "vtkRTEParallel.h"

#include <string>
#include <vector>

namespace rtevtk
{

// The visibility order of the slabs for an eye at solver z `eyeZ` (perspective) or looking
// along +z / -z (parallel): front to back. Every eye ray crosses the slabs monotonically in z,
// so the slab holding the eye comes first and the others follow by their distance from it.
std::vector<int> SlabVisibilityOrder(const std::vector<float>& zLo, const std::vector<float>& zHi,
                                     bool parallel, float eyeZ, float forwardZ);

// Premultiplied radiance and opacity of this rank's part of the image, composited with the
// other ranks' with the "over" operator in `order` (ranks, front to back). The result lands on
// rank 0; the other ranks' buffers are left undefined.
// Uses the registered compositor if there is one (vtkRTEImageCompositor.h), else
// GatherCompositeImages.
bool CompositeImages(const Parallel& parallel, const std::vector<int>& order, int width,
                     int height, std::vector<float>& radiance, std::vector<float>& opacity,
                     std::string& message);

// The same with VTK alone: rank 0 receives the ranks' images one at a time, in `order`, and
// blends them (memory: two images on rank 0; time: linear in the number of ranks).
bool GatherCompositeImages(const Parallel& parallel, const std::vector<int>& order, int width,
                           int height, std::vector<float>& radiance, std::vector<float>& opacity,
                           std::string& message);

} // namespace rtevtk

#endif
