/**
 * @class vtkRTEIceTCompositor
 * @brief VolumeRender's image compositing through ParaView's IceT.
 *
 * The filters (Filters/, VTK only) composite the ranks' partial images with VTK's own messages
 * unless a compositor is registered (vtkRTEImageCompositor.h). Loading this module, as the
 * plugin does, registers Composite: IceT's ordered "over" blend (reduce strategy) of the
 * premultiplied radiance and opacity. The class only carries that registration (ParaView's
 * client-server wrapping loads the module with the plugin); it has no state.
 */
#ifndef vtkRTEIceTCompositor_h
#define vtkRTEIceTCompositor_h

#include "RadiativeTransferCompositingModule.h"
#include "vtkObject.h"

#include <string>
#include <vector>

class vtkMultiProcessController;

class RADIATIVETRANSFERCOMPOSITING_EXPORT vtkRTEIceTCompositor : public vtkObject
{
public:
  static vtkRTEIceTCompositor* New();
  vtkTypeMacro(vtkRTEIceTCompositor, vtkObject);

  /// Register (again) IceT as the filters' compositor; done once when the module loads.
  static void Register();

  /// The compositor itself (rtevtk::ImageCompositor's contract); needs an MPI controller.
  static bool Composite(vtkMultiProcessController* controller, const std::vector<int>& order,
                        int width, int height, std::vector<float>& radiance,
                        std::vector<float>& opacity, std::string& message);

protected:
  vtkRTEIceTCompositor() = default;
  ~vtkRTEIceTCompositor() override = default;

private:
  vtkRTEIceTCompositor(const vtkRTEIceTCompositor&) = delete;
  void operator=(const vtkRTEIceTCompositor&) = delete;
};

#endif
