#include "python/off_thread.h"

#include <chrono>
#include <csignal>
#include <exception>
#include <thread>

#include <pthread.h>

namespace celwater::python {

namespace py = pybind11;

void OffThread::wake() {
    {
        std::lock_guard<std::mutex> lock(mMutex);
        mWoken = true;
    }
    mCondition.notify_all();
}

void OffThread::run(const std::function<void()>& work, const std::function<void()>& onWake) {
    std::exception_ptr failure;
    std::thread thread([&] {
        sigset_t blocked;
        sigemptyset(&blocked);
        sigaddset(&blocked, SIGINT);
        sigaddset(&blocked, SIGTERM);
        pthread_sigmask(SIG_BLOCK, &blocked, nullptr);
        try {
            work();
        } catch (...) {
            failure = std::current_exception();
        }
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mFinished = true;
        }
        mCondition.notify_all();
    });
    std::exception_ptr pending;  // raised after the work has returned; held with the GIL
    while (true) {
        bool finished = false;
        {
            py::gil_scoped_release released;
            std::unique_lock<std::mutex> lock(mMutex);
            mCondition.wait_for(lock, std::chrono::milliseconds(50), [&] { return mWoken || mFinished; });
            mWoken = false;
            finished = mFinished;
        }
        if (!pending) {
            try {
                onWake();
                if (PyErr_CheckSignals() != 0) throw py::error_already_set();
            } catch (...) {
                pending = std::current_exception();
                mStop.store(true);
            }
        }
        if (finished) break;
    }
    {
        py::gil_scoped_release released;
        thread.join();
    }
    if (pending) std::rethrow_exception(pending);
    if (failure) std::rethrow_exception(failure);
}

}  // namespace celwater::python
