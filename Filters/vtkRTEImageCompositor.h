// vtkRTEImageCompositor.h -- the hook through which a ParaView-side module gives VolumeRender a
// compositor for the ranks' partial images (the plugin's RadiativeTransfer::Compositing module
// registers ParaView's IceT when the plugin loads). Without one, the filters (VTK only) composite
// with VTK's own messages: rank 0 gathers the images and blends them in visibility order.
#ifndef vtkRTEImageCompositor_h
#define vtkRTEImageCompositor_h

#include "RadiativeTransferFiltersModule.h"

#include <string>
#include <vector>

class vtkMultiProcessController;

namespace rtevtk
{

// Composite this rank's premultiplied radiance and opacity (width x height each) with the other
// ranks' by the "over" operator, in `order` (ranks, front to back). Called on every rank of
// `controller`; the result lands on rank 0 (the other ranks' buffers are left undefined).
// Returns false with `message` set on failure.
using ImageCompositor = bool (*)(vtkMultiProcessController* controller,
                                 const std::vector<int>& order, int width, int height,
                                 std::vector<float>& radiance, std::vector<float>& opacity,
                                 std::string& message);

// Register a compositor under a name (VolumeRender's field data ImageCompositor reports it);
// nullptr restores the VTK-only one ("VTK gather").
RADIATIVETRANSFERFILTERS_EXPORT void SetImageCompositor(ImageCompositor compositor,
                                                        const char* name);
RADIATIVETRANSFERFILTERS_EXPORT const char* ImageCompositorName();

// While one is open, VolumeRender composites with VTK's own messages even if a compositor is
// registered: for a VolumeRender run inside a render pass (the RTE Volume representation), where
// ParaView's own IceT compositing of the frame is under way.
class RADIATIVETRANSFERFILTERS_EXPORT GatherCompositingScope
{
public:
  GatherCompositingScope();
  ~GatherCompositingScope();
  GatherCompositingScope(const GatherCompositingScope&) = delete;
  GatherCompositingScope& operator=(const GatherCompositingScope&) = delete;
};

} // namespace rtevtk

#endif
