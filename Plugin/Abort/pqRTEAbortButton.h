// pqRTEAbortButton -- the GUI part of the plugin: while a filter of the suite runs in the
// paraview client's own process (builtin session), ParaView's abort button next to the progress
// bar is enabled, and pressing it stops the running stage (as Ctrl-C does: the stage fails as
// aborted and runs again once a property or its input changes).
//
// ParaView 5.11 processes no events while a filter runs, and enables the button only for its own
// operations. So, as ParaView 6 later did for every filter: at the stage's progress checks
// (every 50 ms at most) the client's events are processed, with the rest of the main window
// disabled meanwhile so that nothing but the status bar (progress and abort) takes input. A
// stage does this only once it has run for 0.3 s, so that short ones do not make the window
// flicker.
// On a pvserver the filters run in the server's processes, the client's button stays greyed:
// TimeLimit bounds a run there (docs/Robustness.md).
//
// Test hook: RTE_TEST_PRESS_ABORT_AFTER=<seconds> in the environment posts a mouse press and
// release to the abort button that many seconds into the next stage (Plugin.GUI's abort check):
// the events go the way a user's click goes, so they do nothing unless the button is enabled and
// the events are processed while the stage runs.
#ifndef pqRTEAbortButton_h
#define pqRTEAbortButton_h

#include "vtkRTEStageListener.h"

#include <QElapsedTimer>
#include <QList>
#include <QObject>
#include <QPointer>
#include <QWidget>

class pqRTEAbortButton
  : public QObject
  , public rtevtk::StageListener
{
  Q_OBJECT
  typedef QObject Superclass;

public:
  pqRTEAbortButton(QObject* parent = nullptr);
  ~pqRTEAbortButton() override;

  // pqAutoStartInterface
  void startup();
  void shutdown();

  // rtevtk::StageListener
  void StageStarted() override;
  void StageProgress() override;
  void StageEnded() override;

private Q_SLOTS:
  void onAbort();

private:
  bool InGuiThread() const;
  void Arm();
  void PressForTest();

  // a stage arms the button (and disables the rest of the window) once it has run this long
  static constexpr qint64 kArmAfterMs = 300;
  bool Active = false; // a stage of the suite runs
  bool Armed = false;  // the button is enabled and the window's events are processed
  QList<QPointer<QWidget>> Disabled; // main-window parts disabled while a stage runs
  QElapsedTimer Stage;               // since StageStarted
  qint64 LastEvents = -1;            // ms into the stage of the last processEvents
  double PressAfter = -1.0;          // RTE_TEST_PRESS_ABORT_AFTER, seconds (-1: none)
  bool Pressed = false;

  Q_DISABLE_COPY(pqRTEAbortButton)
};

#endif
