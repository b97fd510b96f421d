// celwater Python module — an evaluated frame as Python objects whose NumPy arrays are views of
// the FrameData's own buffers (no copy): one capsule owns the FrameData and every array keeps it
// alive. When the last array goes, the buffers go back to the job's pool, for the next
// evaluate() to reuse (as the command reuses a frame's buffers for the next frame).
#ifndef CELWATER_PYTHON_FRAME_H
#define CELWATER_PYTHON_FRAME_H

#include <celwater/framedata.h>

#include <pybind11/pybind11.h>

#include <map>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace celwater::python {

/// FrameData buffers given back by Python, taken again by the next evaluate of the same job.
class FramePool {
public:
    std::unique_ptr<FrameData> take();
    void give(std::unique_ptr<FrameData> data);

private:
    std::mutex mMutex;
    std::vector<std::unique_ptr<FrameData>> mFree;
};

/// The faces of a grid of nu × nv (core/geometry/grid_mesh), as read-only int32 arrays, made
/// once per job: a job's topology is the same every frame.
class TopologyCache {
public:
    std::pair<pybind11::object, pybind11::object> faces(int nu, int nv);  ///< (counts, indices)

private:
    std::map<std::pair<int, int>, std::pair<pybind11::object, pybind11::object>> mFaces;
};

/// celwater.Frame of `data` (GIL held). The arrays share its memory; `pool` gets it back.
pybind11::object frameObject(std::unique_ptr<FrameData> data, const std::shared_ptr<FramePool>& pool,
                             TopologyCache& topology);

}  // namespace celwater::python

#endif
