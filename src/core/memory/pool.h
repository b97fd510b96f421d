// celwater — a pool of reusable objects (frame buffers, band buffers): taken by one user at a
// time, given back for the next, so that their storage is reused instead of faulting in fresh
// pages. A pool rather than one object per thread: under TBB, a thread waiting inside a
// parallel loop may start another piece of the same work, which a thread-local would share.
#ifndef CELWATER_CORE_MEMORY_POOL_H
#define CELWATER_CORE_MEMORY_POOL_H

#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace celwater {

template <class T>
class Pool {
public:
    /// An object given back earlier (in any state its last user left it), or a new T.
    std::unique_ptr<T> take() {
        std::lock_guard<std::mutex> lock(mMutex);
        if (mFree.empty()) return std::make_unique<T>();
        std::unique_ptr<T> object = std::move(mFree.back());
        mFree.pop_back();
        return object;
    }
    void give(std::unique_ptr<T> object) {
        if (!object) return;
        std::lock_guard<std::mutex> lock(mMutex);
        mFree.push_back(std::move(object));
    }

    /// An object that goes back to its pool when the lease ends (also on an exception).
    class Lease {
    public:
        Lease(Pool& pool, std::unique_ptr<T> object) : mPool(pool), mObject(std::move(object)) {}
        Lease(const Lease&) = delete;
        Lease& operator=(const Lease&) = delete;
        ~Lease() { mPool.give(std::move(mObject)); }
        T& operator*() const { return *mObject; }
        T* operator->() const { return mObject.get(); }

    private:
        Pool& mPool;
        std::unique_ptr<T> mObject;
    };
    Lease lease() { return Lease(*this, take()); }

private:
    std::mutex mMutex;
    std::vector<std::unique_ptr<T>> mFree;
};

}  // namespace celwater

#endif  // CELWATER_CORE_MEMORY_POOL_H
