// Frame specs in oiiotool's grammar (see framespec.h).
#include "core/framespec/framespec.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <sstream>

namespace celwater {

namespace {

constexpr const char* kExpectedForm = "expected N, N-M, N-MxS or N-MyS";

[[noreturn]] void badPiece(const std::string& piece, const std::string& why = "") {
    std::string msg = "bad frame range \"" + piece + "\": ";
    if (!why.empty()) msg += why + "; ";
    throw FrameSpecError(msg + kExpectedForm);
}

/// Reads an optionally negative decimal int at `pos`, advancing it. False if there is none.
bool readInt(const std::string& s, std::size_t& pos, std::int64_t& out, const std::string& piece) {
    std::size_t p = pos;
    bool negative = false;
    if (p < s.size() && s[p] == '-') {
        negative = true;
        ++p;
    }
    if (p >= s.size() || s[p] < '0' || s[p] > '9') return false;
    std::int64_t value = 0;
    const std::int64_t limit = std::int64_t(std::numeric_limits<int>::max()) + 1;
    for (; p < s.size() && s[p] >= '0' && s[p] <= '9'; ++p) {
        value = value * 10 + (s[p] - '0');
        if (value > limit) badPiece(piece, "number out of range");
    }
    value = negative ? -value : value;
    if (value > std::numeric_limits<int>::max() || value < std::numeric_limits<int>::min())
        badPiece(piece, "number out of range");
    out = value;
    pos = p;
    return true;
}

void appendPiece(const std::string& piece, std::vector<int>& frames) {
    std::size_t pos = 0;
    std::int64_t first = 0;
    if (!readInt(piece, pos, first, piece)) badPiece(piece);
    std::int64_t last = first;
    std::int64_t step = 1;
    bool complement = false;
    if (pos < piece.size()) {
        if (piece[pos] != '-') badPiece(piece);
        ++pos;
        if (!readInt(piece, pos, last, piece)) badPiece(piece);
        if (pos < piece.size()) {
            if (piece[pos] != 'x' && piece[pos] != 'y') badPiece(piece);
            complement = piece[pos] == 'y';
            ++pos;
            if (!readInt(piece, pos, step, piece)) badPiece(piece);
            if (step == 0) badPiece(piece, "the step must not be 0");
            if (pos != piece.size()) badPiece(piece);
        }
    }
    // oiiotool: a negative step counts down from the larger end; N > M counts down too.
    if (step < 0 && first < last) std::swap(first, last);
    const std::int64_t dir = first <= last ? 1 : -1;
    const std::int64_t absStep = step < 0 ? -step : step;
    const std::int64_t span = (last - first) * dir;  // >= 0
    const std::int64_t picked = span / absStep + 1;
    const std::int64_t count = complement ? span + 1 - picked : picked;
    if (std::uint64_t(count) + frames.size() > kMaxFrameCount)
        throw FrameSpecError("frame range \"" + piece + "\" has more than " +
                             std::to_string(kMaxFrameCount) + " frames");
    if (complement) {
        // With a step of 1 the complement is empty whatever the span: do not walk the span
        // ("1-2000000000y1" took seconds). Otherwise span < 2 * count, which is bounded above.
        if (absStep > 1)
            for (std::int64_t k = 0; k <= span; ++k)
                if (k % absStep != 0) frames.push_back(int(first + dir * k));
    } else {
        for (std::int64_t k = 0; k <= span; k += absStep) frames.push_back(int(first + dir * k));
    }
}

}  // namespace

std::vector<int> parseFrameSpec(const std::string& spec) {
    if (spec.empty()) throw FrameSpecError(std::string("empty frame spec: ") + kExpectedForm);
    std::vector<int> frames;
    std::size_t begin = 0;
    while (true) {
        std::size_t comma = spec.find(',', begin);
        std::string piece = spec.substr(begin, comma == std::string::npos ? std::string::npos
                                                                           : comma - begin);
        if (piece.empty())
            throw FrameSpecError("empty piece in frame spec \"" + spec + "\": " + kExpectedForm +
                                 ", joined by commas");
        appendPiece(piece, frames);
        if (comma == std::string::npos) break;
        begin = comma + 1;
    }
    return frames;
}

std::vector<int> uniqueSorted(std::vector<int> frames) {
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    return frames;
}

std::string formatFrameList(const std::vector<int>& frames) {
    std::ostringstream out;
    const std::size_t n = frames.size();
    std::size_t i = 0;
    auto emit = [&](const std::string& text) {
        if (out.tellp() > 0) out << ',';
        out << text;
    };
    while (i < n) {
        std::size_t j = i;  // last index of the run starting at i
        if (i + 1 < n) {
            const std::int64_t d = std::int64_t(frames[i + 1]) - frames[i];
            if (d != 0) {
                j = i + 1;
                while (j + 1 < n && std::int64_t(frames[j + 1]) - frames[j] == d) ++j;
                const std::int64_t absD = d < 0 ? -d : d;
                // Two frames more than one apart read better as "a,b" than as "a-bxS"; a step
                // beyond int cannot be written.
                if ((j == i + 1 && absD != 1) || absD > std::numeric_limits<int>::max()) j = i;
            }
        }
        if (j == i) {
            emit(std::to_string(frames[i]));
        } else {
            const std::int64_t d = std::int64_t(frames[i + 1]) - frames[i];
            const std::int64_t absD = d < 0 ? -d : d;
            std::string text = std::to_string(frames[i]) + "-" + std::to_string(frames[j]);
            if (absD != 1) text += "x" + std::to_string(absD);
            emit(text);
        }
        i = j + 1;
    }
    return out.str();
}

std::vector<int> framesOfRange(int start, int end, int step) {
    if (step < 1)
        throw FrameSpecError("bad frame step " + std::to_string(step) + ": expected 1 or more");
    if (end < start)
        throw FrameSpecError("bad frame range " + std::to_string(start) + " to " +
                             std::to_string(end) + ": expected end >= start");
    const std::int64_t count = (std::int64_t(end) - start) / step + 1;
    if (std::uint64_t(count) > kMaxFrameCount)
        throw FrameSpecError("frame range " + std::to_string(start) + " to " +
                             std::to_string(end) + " has more than " +
                             std::to_string(kMaxFrameCount) + " frames");
    std::vector<int> frames;
    frames.reserve(std::size_t(count));
    for (std::int64_t k = 0; k < count; ++k) frames.push_back(int(start + k * step));
    return frames;
}

}  // namespace celwater
