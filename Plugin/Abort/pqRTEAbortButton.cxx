#include "pqRTEAbortButton.h"

#include "pqApplicationCore.h"
#include "pqCoreUtilities.h"
#include "pqProgressManager.h"

#include <QApplication>
#include <QMainWindow>
#include <QMouseEvent>
#include <QStatusBar>
#include <QThread>
#include <QToolButton>

#include <cstdio>
#include <cstdlib>

pqRTEAbortButton::pqRTEAbortButton(QObject* parent)
  : Superclass(parent)
{
}

pqRTEAbortButton::~pqRTEAbortButton()
{
  rtevtk::SetStageListener(nullptr);
}

void pqRTEAbortButton::startup()
{
  pqApplicationCore* core = pqApplicationCore::instance();
  pqProgressManager* progress = core ? core->getProgressManager() : nullptr;
  if (!progress)
  {
    return; // not the GUI client
  }
  QObject::connect(progress, SIGNAL(abort()), this, SLOT(onAbort()));
  rtevtk::SetStageListener(this);
}

void pqRTEAbortButton::shutdown()
{
  rtevtk::SetStageListener(nullptr);
}

bool pqRTEAbortButton::InGuiThread() const
{
  return QApplication::instance() && QThread::currentThread() == QApplication::instance()->thread();
}

void pqRTEAbortButton::StageStarted()
{
  if (this->Active || !pqApplicationCore::instance() || !this->InGuiThread())
  {
    return;
  }
  this->Active = true;
  this->Armed = false;
  this->Pressed = false;
  this->LastEvents = -1;
  this->Stage.start();
  const char* press = std::getenv("RTE_TEST_PRESS_ABORT_AFTER");
  this->PressAfter = press && *press ? std::atof(press) : -1.0;
}

void pqRTEAbortButton::Arm()
{
  // Everything in the main window but its status bar (the progress bar and the abort button)
  // stops taking input while events are processed during the stage.
  this->Armed = true;
  this->Disabled.clear();
  if (QMainWindow* window = qobject_cast<QMainWindow*>(pqCoreUtilities::mainWidget()))
  {
    for (QWidget* w : window->findChildren<QWidget*>(QString(), Qt::FindDirectChildrenOnly))
    {
      if (w->isEnabled() && !qobject_cast<QStatusBar*>(w))
      {
        this->Disabled.push_back(w);
        w->setEnabled(false);
      }
    }
  }
  pqApplicationCore::instance()->getProgressManager()->setEnableAbort(true);
}

void pqRTEAbortButton::StageProgress()
{
  if (!this->Active || !this->InGuiThread())
  {
    return;
  }
  const qint64 now = this->Stage.elapsed();
  if (now < kArmAfterMs || (this->LastEvents >= 0 && now - this->LastEvents < 50))
  {
    return; // short stages leave the window as it is (no flicker)
  }
  if (!this->Armed)
  {
    this->Arm();
  }
  this->LastEvents = now;
  if (this->PressAfter >= 0.0 && !this->Pressed && now >= this->PressAfter * 1000.0)
  {
    this->PressForTest();
  }
  // the user's click on the abort button (and repaints of the progress bar) reach the GUI here
  QApplication::processEvents(QEventLoop::ExcludeSocketNotifiers);
}

void pqRTEAbortButton::StageEnded()
{
  if (!this->Active)
  {
    return;
  }
  this->Active = false;
  if (!this->Armed)
  {
    return;
  }
  this->Armed = false;
  for (const QPointer<QWidget>& w : this->Disabled)
  {
    if (w)
    {
      w->setEnabled(true);
    }
  }
  this->Disabled.clear();
  if (pqApplicationCore* core = pqApplicationCore::instance())
  {
    core->getProgressManager()->setEnableAbort(false);
  }
}

void pqRTEAbortButton::onAbort()
{
  if (this->Active && this->Armed)
  {
    std::fprintf(stderr, "RadiativeTransfer: abort pressed, stopping the running stage\n");
    rtevtk::RequestStop();
  }
}

void pqRTEAbortButton::PressForTest()
{
  this->Pressed = true;
  QWidget* window = pqCoreUtilities::mainWidget();
  QToolButton* button = window ? window->findChild<QToolButton*>("AbortButton") : nullptr;
  std::fprintf(stderr, "RadiativeTransfer test hook: pressing the abort button (%s) %.2f s into the stage\n",
    button ? (button->isEnabled() ? "enabled" : "disabled") : "not found",
    this->Stage.elapsed() / 1000.0);
  if (!button)
  {
    return;
  }
  const QPoint centre = button->rect().center();
  QApplication::postEvent(button,
    new QMouseEvent(QEvent::MouseButtonPress, centre, button->mapToGlobal(centre), Qt::LeftButton,
      Qt::LeftButton, Qt::NoModifier));
  QApplication::postEvent(button,
    new QMouseEvent(QEvent::MouseButtonRelease, centre, button->mapToGlobal(centre),
      Qt::LeftButton, Qt::NoButton, Qt::NoModifier));
}
