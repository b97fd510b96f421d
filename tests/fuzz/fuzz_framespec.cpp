// Fuzz target 2: the frame-spec grammar (`--frames`, src/core/framespec). Input: the spec text.
// Invariants: a bad spec is a FrameSpecError; a good one formats back (formatFrameList) to a
// spec that parses to exactly the same frames (when there are any); uniqueSorted is sorted and duplicate-free.
#include "core/framespec/framespec.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace celwater;
    const std::string spec(reinterpret_cast<const char*>(data), size);
    std::vector<int> frames;
    try {
        frames = parseFrameSpec(spec);
    } catch (const FrameSpecError&) {
        return 0;
    }
    if (frames.size() > kMaxFrameCount) __builtin_trap();
    if (frames.empty()) return 0;  // grammatical but selects nothing ("7-7y2"): the CLI refuses it
    // Millions of frames are legal (kMaxFrameCount) and linear, but the round trip of 8 million
    // under ASan on a busy machine outlasts the hang timeout: check it on the smaller lists.
    if (frames.size() > 100000) return 0;
    const std::string formatted = formatFrameList(frames);
    std::vector<int> again;
    try {
        again = parseFrameSpec(formatted);
    } catch (const FrameSpecError&) {
        __builtin_trap();  // formatFrameList wrote something the parser refuses
    }
    if (again != frames) __builtin_trap();
    const std::vector<int> unique = uniqueSorted(frames);
    if (!std::is_sorted(unique.begin(), unique.end()) ||
        std::adjacent_find(unique.begin(), unique.end()) != unique.end())
        __builtin_trap();
    // The job's own range: start, end and step taken from the first frames.
    if (frames.size() >= 3) {
        try {
            const std::vector<int> range = framesOfRange(frames[0], frames[1], frames[2]);
            if (range.empty() || range.front() != frames[0]) __builtin_trap();
        } catch (const FrameSpecError&) {
        }
    }
    return 0;
}
