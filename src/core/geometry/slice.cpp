// Plane sections of meshes (see slice.h).
#include "core/geometry/slice.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>

namespace celwater {

namespace {

using EdgeKey = std::pair<int, int>;  // mesh edge (lower index first): the crossing point's id

EdgeKey key(int a, int b) { return a < b ? EdgeKey(a, b) : EdgeKey(b, a); }

double loopArea(const std::vector<glm::dvec2>& p) {
    double a = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const glm::dvec2 &u = p[i], &v = p[(i + 1) % p.size()];
        a += u.x * v.y - v.x * u.y;
    }
    return 0.5 * a;
}

}  // namespace

std::vector<std::vector<glm::dvec2>> sliceAtHeight(const PolyMesh& mesh, double height) {
    const int n = static_cast<int>(mesh.points.size());
    std::map<EdgeKey, glm::dvec2> crossing;
    std::map<EdgeKey, std::vector<EdgeKey>> next;  // crossing -> crossings it joins
    auto above = [&](int i) { return mesh.points[static_cast<std::size_t>(i)].y >= height; };
    auto at = [&](int a, int b) {
        const EdgeKey k = key(a, b);
        auto it = crossing.find(k);
        if (it != crossing.end()) return k;
        const glm::dvec3 &p = mesh.points[static_cast<std::size_t>(k.first)],
                         &q = mesh.points[static_cast<std::size_t>(k.second)];
        const double t = (height - p.y) / (q.y - p.y);
        crossing[k] = glm::dvec2(p.x + t * (q.x - p.x), p.z + t * (q.z - p.z));
        return k;
    };
    std::size_t offset = 0;
    for (int count : mesh.faceCounts) {
        if (count < 3 || offset + static_cast<std::size_t>(count) > mesh.faceIndices.size()) break;
        const int* f = &mesh.faceIndices[offset];
        offset += static_cast<std::size_t>(count);
        bool valid = true;
        for (int k = 0; k < count; ++k) valid &= f[k] >= 0 && f[k] < n;
        if (!valid) continue;
        for (int k = 1; k + 1 < count; ++k) {
            const int tri[3] = {f[0], f[k], f[k + 1]};
            std::vector<EdgeKey> cut;
            for (int e = 0; e < 3; ++e) {
                const int a = tri[e], b = tri[(e + 1) % 3];
                if (above(a) != above(b)) cut.push_back(at(a, b));
            }
            if (cut.size() != 2) continue;
            next[cut[0]].push_back(cut[1]);
            next[cut[1]].push_back(cut[0]);
        }
    }
    // Chain the segments: walk from each unvisited crossing (an open chain's end first).
    std::vector<std::vector<glm::dvec2>> loops;
    std::map<EdgeKey, bool> seen;
    auto walk = [&](EdgeKey start) {
        std::vector<glm::dvec2> loop;
        EdgeKey cur = start, prev{-1, -1};
        while (!seen[cur]) {
            seen[cur] = true;
            loop.push_back(crossing[cur]);
            EdgeKey step{-1, -1};
            for (const EdgeKey& k : next[cur])
                if (k != prev && !seen[k]) {
                    step = k;
                    break;
                }
            if (step.first < 0) break;
            prev = cur;
            cur = step;
        }
        if (loop.size() >= 2) loops.push_back(std::move(loop));
    };
    for (const auto& [k, links] : next)
        if (links.size() == 1 && !seen[k]) walk(k);
    for (const auto& [k, links] : next)
        if (!seen[k]) walk(k);
    return loops;
}

std::vector<glm::dvec2> waterline(const std::vector<std::vector<glm::dvec2>>& loops, int count) {
    const std::vector<glm::dvec2>* best = nullptr;
    double bestArea = 0.0;
    for (const auto& l : loops)
        if (l.size() >= 3 && std::abs(loopArea(l)) > bestArea) {
            bestArea = std::abs(loopArea(l));
            best = &l;
        }
    if (!best || count < 3) return {};
    std::vector<glm::dvec2> ring = *best;
    if (loopArea(ring) < 0.0) std::reverse(ring.begin(), ring.end());
    // Start at the bow (largest x): control points then read bow, one side, stern, other side.
    std::rotate(ring.begin(),
                std::max_element(ring.begin(), ring.end(),
                                 [](const glm::dvec2& a, const glm::dvec2& b) { return a.x < b.x; }),
                ring.end());
    std::vector<double> s(ring.size() + 1, 0.0);
    for (std::size_t i = 0; i < ring.size(); ++i)
        s[i + 1] = s[i] + glm::length(ring[(i + 1) % ring.size()] - ring[i]);
    std::vector<glm::dvec2> out;
    std::size_t seg = 0;
    for (int k = 0; k < count; ++k) {
        const double target = s.back() * k / count;
        while (seg + 1 < ring.size() && s[seg + 1] < target) ++seg;
        const double len = s[seg + 1] - s[seg];
        const double t = len > 0.0 ? (target - s[seg]) / len : 0.0;
        out.push_back(ring[seg] + t * (ring[(seg + 1) % ring.size()] - ring[seg]));
    }
    return out;
}

}  // namespace celwater
