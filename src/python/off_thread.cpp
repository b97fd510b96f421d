#include "python/off_thread.h"

#include <chrono>
#include <csignal>
#include <exception>
#include <thread>
#include <vector>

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

namespace {

/// A thread kept for the next call (starting one per evaluate() cost more than a small frame):
/// SIGINT and SIGTERM blocked, it runs one task at a time.
class Worker {
public:
    Worker() : mThread([this] { loop(); }) {}

    void post(std::function<void()> task) {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mTask = std::move(task);
        }
        mCondition.notify_one();
    }

private:
    void loop() {
        sigset_t blocked;
        sigemptyset(&blocked);
        sigaddset(&blocked, SIGINT);
        sigaddset(&blocked, SIGTERM);
        pthread_sigmask(SIG_BLOCK, &blocked, nullptr);
        while (true) {
            std::function<void()> task;
            {
                std::unique_lock<std::mutex> lock(mMutex);
                mCondition.wait(lock, [this] { return bool(mTask); });
                task = std::move(mTask);
                mTask = nullptr;
            }
            task();
        }
    }

    std::mutex mMutex;
    std::condition_variable mCondition;
    std::function<void()> mTask;
    std::thread mThread;
};

/// Idle workers; one per call in flight (calls from several Python threads run side by side).
/// They live as long as the process (never joined: a detached wait at exit).
std::mutex gIdleMutex;
std::vector<Worker*> gIdle;

Worker* takeWorker() {
    std::lock_guard<std::mutex> lock(gIdleMutex);
    if (gIdle.empty()) return new Worker();
    Worker* w = gIdle.back();
    gIdle.pop_back();
    return w;
}

void giveWorker(Worker* w) {
    std::lock_guard<std::mutex> lock(gIdleMutex);
    gIdle.push_back(w);
}

}  // namespace

void OffThread::run(const std::function<void()>& work, const std::function<void()>& onWake) {
    std::exception_ptr failure;
    Worker* worker = takeWorker();
    worker->post([&] {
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
    giveWorker(worker);  // its task has returned (mFinished), so it is idle again
    if (pending) std::rethrow_exception(pending);
    if (failure) std::rethrow_exception(failure);
}

}  // namespace celwater::python
