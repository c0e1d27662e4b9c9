// vtkRTEStageListener.h -- the hook through which an application shows that a stage of the suite
// is running and lets the user stop it. The plugin's GUI part (Plugin/Abort) uses it to enable
// ParaView's abort button next to the progress bar; the filters themselves know nothing of Qt.
#ifndef vtkRTEStageListener_h
#define vtkRTEStageListener_h

#include "RadiativeTransferFiltersModule.h"

namespace rtevtk
{

// Told when the outermost running filter of the suite starts and ends its RequestData, and at
// each of its progress checks in between (at least every second while a stage computes: the
// backends check between batches of layers, rows or sweeps). All three calls come from the
// thread that runs the filter.
class StageListener
{
public:
  virtual ~StageListener() = default;
  virtual void StageStarted() = 0;
  virtual void StageProgress() = 0;
  virtual void StageEnded() = 0;
};

// One listener per process (nullptr: none). The caller keeps it alive while it is set.
RADIATIVETRANSFERFILTERS_EXPORT void SetStageListener(StageListener* listener);

// Stop the running stage at its next progress check, as Ctrl-C does (vtkRTEAdapter.h,
// InterruptScope): the stage fails as aborted, no AbortExecute flag is left set, and it runs
// again once a property or its input changes. Ignored when no filter of the suite is running.
RADIATIVETRANSFERFILTERS_EXPORT void RequestStop();

// While one is open, the listener is not told of the stages that run (a filter of the suite
// run inside a render pass, by the RTE Volume representation: the GUI must not process events
// there).
class RADIATIVETRANSFERFILTERS_EXPORT QuietStageScope
{
public:
  QuietStageScope();
  ~QuietStageScope();
  QuietStageScope(const QuietStageScope&) = delete;
  QuietStageScope& operator=(const QuietStageScope&) = delete;
};

} // namespace rtevtk

#endif
