// celwater Python module — celwater's work runs on a thread of its own while the caller's thread
// (Python's main thread, the one that handles signals) waits with the GIL released, waking to
// deliver progress and to notice Ctrl-C: Python's SIGINT handler only sets a flag, which
// PyErr_CheckSignals() turns into KeyboardInterrupt on the main thread.
#ifndef CELWATER_PYTHON_OFF_THREAD_H
#define CELWATER_PYTHON_OFF_THREAD_H

#include <pybind11/pybind11.h>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>

namespace celwater::python {

class OffThread {
public:
    /// Runs `work` on a thread of celwater's and waits for it. SIGINT and SIGTERM are blocked on
    /// that thread, and so on every TBB worker it starts: a signal then reaches only Python's threads
    /// and never interrupts one of celwater's system calls (a write cut short by EINTR). While
    /// waiting, `onWake` runs on this thread with the GIL held whenever wake() is called and
    /// every 50 ms. A KeyboardInterrupt (or any exception from a signal handler or from
    /// `onWake`) sets stop() and is raised once `work` has returned: the work sees stop() and
    /// ends the way the command ends on SIGINT. Else an exception from `work` is rethrown.
    void run(const std::function<void()>& work, const std::function<void()>& onWake);
    /// Any thread: something for onWake.
    void wake();
    bool stop() const { return mStop.load(); }

private:
    std::mutex mMutex;
    std::condition_variable mCondition;
    bool mWoken = false;
    bool mFinished = false;
    std::atomic<bool> mStop{false};
};

}  // namespace celwater::python

#endif
