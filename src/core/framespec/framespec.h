// celwater — frame specs: oiiotool's grammar for lists of frame numbers (`--frames`, the range in
// `name.1-10#.exr`). Pure string work, no I/O.
//
// Grammar (no whitespace anywhere; frame numbers and steps are decimal ints, maybe negative):
//
//     spec  := piece ("," piece)*
//     piece := N                 one frame
//            | N "-" M           every frame from N to M, inclusive; counts down when N > M
//            | N "-" M "x" S     every S-th frame from N towards M (N, N±S, N±2S, ... up to M)
//            | N "-" M "y" S     the frames of N-M that N-MxS leaves out (the complement)
//
// A negative S makes the range count down from the larger of N and M. Steps and complements are
// counted from the frame where the count starts, as oiiotool does, so the last frame is reached
// only when the distance is a multiple of S. Pieces are concatenated in the order given; duplicates are kept (use
// uniqueSorted() to run each frame once).
//
// Examples (each is a row of tests/unit/TestFrameSpec.cc):
//
//     "1001"            -> 1001
//     "1001-1005"       -> 1001 1002 1003 1004 1005
//     "1-10x2"          -> 1 3 5 7 9
//     "1-10x3"          -> 1 4 7 10
//     "10-1"            -> 10 9 8 7 6 5 4 3 2 1
//     "10-1x3"          -> 10 7 4 1
//     "1-10x-3"         -> 10 7 4 1
//     "1-10y-3"         -> 9 8 6 5 3 2
//     "1-10y3"          -> 2 3 5 6 8 9
//     "1-5y2"           -> 2 4
//     "1-3,7,10-20x5"   -> 1 2 3 7 10 15 20
//     "-5-5x5"          -> -5 0 5
//     "-10--8"          -> -10 -9 -8
//     "3--1"            -> 3 2 1 0 -1
//     "-3"              -> -3
//     "5,1-3,2"         -> 5 1 2 3 2
//
// Errors: an empty spec, an empty piece ("1,,2", a trailing comma), anything that is not the
// grammar above ("1-x", "1 -5", "1-5x"), a step of 0, a number outside int, or a spec that
// expands to more than kMaxFrameCount frames throw FrameSpecError. The message quotes the
// offending piece and the expected form, e.g.
//     bad frame range "1-x": expected N, N-M, N-MxS or N-MyS
#ifndef CELWATER_CORE_FRAMESPEC_FRAMESPEC_H
#define CELWATER_CORE_FRAMESPEC_FRAMESPEC_H

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace celwater {

/// A frame spec or a frame range that does not follow the grammar above.
class FrameSpecError : public std::invalid_argument {
public:
    explicit FrameSpecError(const std::string& what) : std::invalid_argument(what) {}
};

/// The most frames one spec may expand to (guards against "1-2000000000" filling memory).
constexpr std::size_t kMaxFrameCount = 10000000;

/// The frames of `spec`, in the order the spec gives them, duplicates kept. Throws FrameSpecError.
std::vector<int> parseFrameSpec(const std::string& spec);

/// `frames` sorted ascending with duplicates removed: the order a job runs them in.
std::vector<int> uniqueSorted(std::vector<int> frames);

/// A short spec for `frames` that parseFrameSpec() expands back to exactly `frames` (same order,
/// same duplicates): runs of consecutive frames become "N-M", runs of three or more with a
/// constant step S become "N-MxS" (counting down when the run does). An empty list gives "".
/// E.g. {1001..1010, 1020} -> "1001-1010,1020"; {1, 3, 5, 7} -> "1-7x2"; {5, 4, 3} -> "5-3".
std::string formatFrameList(const std::vector<int>& frames);

/// The frames of a job's frame block: start, start+step, ... up to end (inclusive; end itself
/// only when end - start is a multiple of step). Needs step >= 1 and end >= start, otherwise
/// throws FrameSpecError. E.g. (1001, 1010, 4) -> 1001 1005 1009.
std::vector<int> framesOfRange(int start, int end, int step);

}  // namespace celwater

#endif  // CELWATER_CORE_FRAMESPEC_FRAMESPEC_H
