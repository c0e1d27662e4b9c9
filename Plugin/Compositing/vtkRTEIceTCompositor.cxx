#include "vtkRTEIceTCompositor.h"

#include "vtkIceTContext.h"
#include "vtkMPIController.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkRTEImageCompositor.h"

#include <IceT.h>

vtkStandardNewMacro(vtkRTEIceTCompositor);

namespace
{
// the plugin loads this module: from then on VolumeRender composites through IceT
const bool registered = (vtkRTEIceTCompositor::Register(), true);
} // namespace

void vtkRTEIceTCompositor::Register()
{
  rtevtk::SetImageCompositor(&vtkRTEIceTCompositor::Composite, "IceT");
}

bool vtkRTEIceTCompositor::Composite(vtkMultiProcessController* controller,
  const std::vector<int>& order, int width, int height, std::vector<float>& radiance,
  std::vector<float>& opacity, std::string& message)
{
  (void)registered;
  if (!vtkMPIController::SafeDownCast(controller))
  {
    message = "IceT image compositing needs an MPI controller";
    return false;
  }
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  std::vector<float> rgba(4 * pixels);
  for (std::size_t i = 0; i < pixels; ++i)
  {
    rgba[4 * i] = radiance[i];
    rgba[4 * i + 1] = radiance[i];
    rgba[4 * i + 2] = radiance[i];
    rgba[4 * i + 3] = opacity[i];
  }
  vtkNew<vtkIceTContext> context;
  context->SetController(controller);
  context->MakeCurrent();
  icetResetTiles();
  icetAddTile(0, 0, width, height, 0);
  icetSetColorFormat(ICET_IMAGE_COLOR_RGBA_FLOAT);
  icetSetDepthFormat(ICET_IMAGE_DEPTH_NONE);
  icetCompositeMode(ICET_COMPOSITE_MODE_BLEND);
  icetEnable(ICET_ORDERED_COMPOSITE);
  std::vector<IceTInt> ranks(order.begin(), order.end());
  icetCompositeOrder(ranks.data());
  icetStrategy(ICET_STRATEGY_REDUCE);
  icetSingleImageStrategy(ICET_SINGLE_IMAGE_STRATEGY_AUTOMATIC);
  icetDisable(ICET_FLOATING_VIEWPORT);
  const IceTInt viewport[4] = { 0, 0, width, height };
  const IceTDouble identity[16] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 };
  const IceTFloat background[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
  IceTImage image =
    icetCompositeImage(rgba.data(), nullptr, viewport, identity, identity, background);
  if (controller->GetLocalProcessId() == 0)
  {
    if (icetImageIsNull(image) || icetImageGetWidth(image) != width ||
      icetImageGetHeight(image) != height)
    {
      message = "IceT returned no image";
      return false;
    }
    const IceTFloat* c = icetImageGetColorcf(image);
    for (std::size_t i = 0; i < pixels; ++i)
    {
      radiance[i] = c[4 * i];
      opacity[i] = c[4 * i + 3];
    }
  }
  return true;
}
