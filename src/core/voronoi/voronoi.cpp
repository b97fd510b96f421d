// The one CGAL translation unit of the Voronoi module (see voronoi.h for the method).
#include "core/voronoi/voronoi.h"

// No GMP: celwater_core does not link libgmp, and Epick's exact fall-back (used only for
// near-degenerate predicates) works with CGAL's own multiprecision types instead.
#ifndef CGAL_DISABLE_GMP
#define CGAL_DISABLE_GMP 1
#endif
#undef CGAL_USE_GMPXX

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace celwater {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;

/// A point of the triangulation: a site (canonical copy, ghost copy or mirror image).
struct ExtPoint {
    glm::dvec2 p;
    int id;    ///< identity for vertex keys: the site (periodic) or the point's own index (bounded)
    int site;  ///< the site it copies, or -1 for a mirror image (bounded)
    int ox;    ///< lattice offset of a periodic copy
    int oy;
};

glm::dvec2 circumcenter(const glm::dvec2& a, const glm::dvec2& b, const glm::dvec2& c) {
    const glm::dvec2 ab = b - a;
    const glm::dvec2 ac = c - a;
    const double d = 2.0 * (ab.x * ac.y - ab.y * ac.x);
    const double ab2 = ab.x * ab.x + ab.y * ab.y;
    const double ac2 = ac.x * ac.x + ac.y * ac.y;
    return a + glm::dvec2((ac.y * ab2 - ab.y * ac2) / d, (ab.x * ac2 - ac.x * ab2) / d);
}

using FaceKey = std::array<long long, 7>;
using EdgeKey = std::array<long long, 4>;

class Builder {
public:
    Builder(VoronoiDiagram& out, std::vector<ExtPoint> ext, int canonical, glm::dvec2 coverLo,
            glm::dvec2 coverHi, bool check)
        : mOut(out), mExt(std::move(ext)), mCanonical(canonical), mCoverLo(coverLo),
          mCoverHi(coverHi), mCheck(check) {}

    /// False when a cell's faces are not provably Delaunay faces of the whole (periodic) set.
    bool run() {
        std::vector<std::pair<Kernel::Point_2, int>> pts;
        pts.reserve(mExt.size());
        for (std::size_t i = 0; i < mExt.size(); ++i)
            pts.emplace_back(Kernel::Point_2(mExt[i].p.x, mExt[i].p.y), static_cast<int>(i));
        Delaunay dt;
        dt.insert(pts.begin(), pts.end());

        std::vector<Delaunay::Vertex_handle> handles(static_cast<std::size_t>(mCanonical));
        for (auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v)
            if (v->info() < mCanonical) handles[static_cast<std::size_t>(v->info())] = v;

        mOut.vertices.clear();
        mOut.edges.clear();
        mOut.cells.assign(mOut.sites.size(), VoronoiCell{});
        mVertexKeys.clear();
        mEdgeKeys.clear();
        const glm::dvec2 period = mOut.hi - mOut.lo;

        std::vector<Delaunay::Face_handle> faces;
        for (int ci = 0; ci < mCanonical; ++ci) {
            Delaunay::Vertex_handle vh = handles[static_cast<std::size_t>(ci)];
            if (vh == Delaunay::Vertex_handle()) continue;
            const int site = mExt[static_cast<std::size_t>(ci)].site;
            faces.clear();
            auto fc = dt.incident_faces(vh);
            auto done = fc;
            if (fc == nullptr) continue;
            do {
                if (dt.is_infinite(fc)) {
                    if (mCheck) return false;
                    throw std::runtime_error("buildVoronoi: unbounded cell (internal error)");
                }
                faces.push_back(fc);
            } while (++fc != done);

            VoronoiCell& cell = mOut.cells[static_cast<std::size_t>(site)];
            const std::size_t m = faces.size();
            for (std::size_t k = 0; k < m; ++k) {
                int a = faces[k]->vertex(0)->info();
                int b = faces[k]->vertex(1)->info();
                int c = faces[k]->vertex(2)->info();
                const glm::dvec2 cc = circumcenter(pa(a), pa(b), pa(c));
                if (mCheck) {
                    const double r = glm::length(cc - pa(a));
                    if (cc.x - r < mCoverLo.x || cc.y - r < mCoverLo.y || cc.x + r > mCoverHi.x ||
                        cc.y + r > mCoverHi.y)
                        return false;
                }
                glm::dvec2 shift(0.0);
                const int v = vertexOf(a, b, c, cc, period, shift);
                cell.corners.push_back(v);
                cell.shifts.push_back(shift);
            }
            for (std::size_t k = 0; k < m; ++k) {
                const Delaunay::Face_handle f = faces[k];
                const Delaunay::Face_handle g = faces[(k + 1) % m];
                int shared = -1;
                for (int i = 0; i < 3 && shared < 0; ++i) {
                    if (f->vertex(i) == vh) continue;
                    for (int j = 0; j < 3; ++j)
                        if (g->vertex(j) == f->vertex(i)) shared = f->vertex(i)->info();
                }
                bool reversed = false;
                const int e = edgeOf(site, ci, shared, cell, k, (k + 1) % m, period, reversed);
                cell.edges.push_back(e);
                cell.reversed.push_back(reversed);
            }
        }
        return true;
    }

private:
    glm::dvec2 pa(int i) const { return mExt[static_cast<std::size_t>(i)].p; }

    int vertexOf(int a, int b, int c, const glm::dvec2& cc, const glm::dvec2& period,
                 glm::dvec2& shift) {
        std::array<const ExtPoint*, 3> e{&mExt[static_cast<std::size_t>(a)],
                                         &mExt[static_cast<std::size_t>(b)],
                                         &mExt[static_cast<std::size_t>(c)]};
        std::sort(e.begin(), e.end(), [](const ExtPoint* x, const ExtPoint* y) {
            if (x->id != y->id) return x->id < y->id;
            if (x->ox != y->ox) return x->ox < y->ox;
            return x->oy < y->oy;
        });
        const FaceKey key{e[0]->id, e[1]->id, e[1]->ox - e[0]->ox, e[1]->oy - e[0]->oy,
                          e[2]->id, e[2]->ox - e[0]->ox, e[2]->oy - e[0]->oy};
        auto it = mVertexKeys.find(key);
        int index;
        if (it == mVertexKeys.end()) {
            glm::dvec2 canon = cc;
            if (mOut.periodic) {
                canon.x -= std::floor((cc.x - mOut.lo.x) / period.x) * period.x;
                canon.y -= std::floor((cc.y - mOut.lo.y) / period.y) * period.y;
                if (canon.x >= mOut.hi.x) canon.x = mOut.lo.x;  // rounding at the top edge
                if (canon.y >= mOut.hi.y) canon.y = mOut.lo.y;
            }
            index = static_cast<int>(mOut.vertices.size());
            mOut.vertices.push_back(canon);
            mVertexKeys.emplace(key, index);
        } else {
            index = it->second;
        }
        if (mOut.periodic) {
            const glm::dvec2 d = cc - mOut.vertices[static_cast<std::size_t>(index)];
            shift = glm::dvec2(std::round(d.x / period.x) * period.x,
                               std::round(d.y / period.y) * period.y);
        }
        return index;
    }

    int edgeOf(int site, int ci, int neighbour, const VoronoiCell& cell, std::size_t k0,
               std::size_t k1, const glm::dvec2& period, bool& reversed) {
        const ExtPoint& nb = mExt[static_cast<std::size_t>(neighbour)];
        const ExtPoint& me = mExt[static_cast<std::size_t>(ci)];
        VoronoiEdge edge;
        edge.v0 = cell.corners[k0];
        edge.v1 = cell.corners[k1];
        edge.shift0 = cell.shifts[k0];
        edge.shift1 = cell.shifts[k1];
        edge.site0 = site;
        edge.site1 = nb.site;
        if (nb.site < 0) {  // box side of a bounded diagram: this cell's alone
            reversed = false;
            mOut.edges.push_back(edge);
            return static_cast<int>(mOut.edges.size()) - 1;
        }
        const int a = me.id;
        const int b = nb.id;
        const int ox = nb.ox;
        const int oy = nb.oy;
        const bool owner = a < b || (a == b && (ox > 0 || (ox == 0 && oy > 0)));
        const EdgeKey key = owner ? EdgeKey{a, b, ox, oy} : EdgeKey{b, a, -ox, -oy};
        auto it = mEdgeKeys.find(key);
        if (it != mEdgeKeys.end()) {
            reversed = !owner;
            return it->second;
        }
        if (!owner) {  // store it as the owner sees it: owner on the left, owner's frame
            const glm::dvec2 off(ox * period.x, oy * period.y);
            std::swap(edge.v0, edge.v1);
            edge.shift0 = cell.shifts[k1] - off;
            edge.shift1 = cell.shifts[k0] - off;
            edge.site0 = nb.site;
            edge.site1 = site;
            if (!mOut.periodic) edge.shift0 = edge.shift1 = glm::dvec2(0.0);
        }
        reversed = !owner;
        mOut.edges.push_back(edge);
        const int index = static_cast<int>(mOut.edges.size()) - 1;
        mEdgeKeys.emplace(key, index);
        return index;
    }

    VoronoiDiagram& mOut;
    std::vector<ExtPoint> mExt;
    int mCanonical;
    glm::dvec2 mCoverLo;
    glm::dvec2 mCoverHi;
    bool mCheck;
    std::map<FaceKey, int> mVertexKeys;
    std::map<EdgeKey, int> mEdgeKeys;
};

/// Indices of the sites to triangulate: the first of each group of identical positions.
std::vector<int> distinctSites(const std::vector<glm::dvec2>& sites) {
    std::vector<int> order(sites.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
        const glm::dvec2& p = sites[static_cast<std::size_t>(a)];
        const glm::dvec2& q = sites[static_cast<std::size_t>(b)];
        if (p.x != q.x) return p.x < q.x;
        if (p.y != q.y) return p.y < q.y;
        return a < b;
    });
    std::vector<int> keep;
    for (std::size_t i = 0; i < order.size(); ++i)
        if (i == 0 || sites[static_cast<std::size_t>(order[i])] !=
                          sites[static_cast<std::size_t>(order[i - 1])])
            keep.push_back(order[i]);
    std::sort(keep.begin(), keep.end());
    return keep;
}

void checkBox(glm::dvec2 lo, glm::dvec2 hi) {
    if (!(hi.x > lo.x && hi.y > lo.y))
        throw std::invalid_argument("Voronoi: the box must have hi > lo in x and y");
}

}  // namespace

VoronoiDiagram buildVoronoi(const std::vector<glm::dvec2>& sites, glm::dvec2 lo, glm::dvec2 hi) {
    checkBox(lo, hi);
    VoronoiDiagram out;
    out.lo = lo;
    out.hi = hi;
    out.periodic = false;
    // Strictly inside, so that a site never coincides with its own mirror image.
    const glm::dvec2 eps = (hi - lo) * 1e-9;
    for (const glm::dvec2& s : sites) out.sites.push_back(glm::clamp(s, lo + eps, hi - eps));
    out.cells.assign(out.sites.size(), VoronoiCell{});
    if (out.sites.empty()) return out;

    const std::vector<int> keep = distinctSites(out.sites);
    std::vector<ExtPoint> ext;
    ext.reserve(keep.size() * 5);
    for (int s : keep)
        ext.push_back({out.sites[static_cast<std::size_t>(s)], 0, s, 0, 0});
    const int canonical = static_cast<int>(ext.size());
    for (int side = 0; side < 4; ++side)
        for (int i = 0; i < canonical; ++i) {
            glm::dvec2 p = ext[static_cast<std::size_t>(i)].p;
            if (side == 0) p.x = 2.0 * lo.x - p.x;
            if (side == 1) p.x = 2.0 * hi.x - p.x;
            if (side == 2) p.y = 2.0 * lo.y - p.y;
            if (side == 3) p.y = 2.0 * hi.y - p.y;
            ext.push_back({p, 0, -1, 0, 0});
        }
    for (std::size_t i = 0; i < ext.size(); ++i) ext[i].id = static_cast<int>(i);
    Builder builder(out, std::move(ext), canonical, lo, hi, false);
    builder.run();
    return out;
}

VoronoiDiagram buildPeriodicVoronoi(const std::vector<glm::dvec2>& sites, glm::dvec2 lo,
                                    glm::dvec2 hi) {
    checkBox(lo, hi);
    VoronoiDiagram out;
    out.lo = lo;
    out.hi = hi;
    out.periodic = true;
    const glm::dvec2 period = hi - lo;
    for (glm::dvec2 s : sites) {
        s.x -= std::floor((s.x - lo.x) / period.x) * period.x;
        s.y -= std::floor((s.y - lo.y) / period.y) * period.y;
        if (s.x >= hi.x) s.x = lo.x;
        if (s.y >= hi.y) s.y = lo.y;
        out.sites.push_back(s);
    }
    out.cells.assign(out.sites.size(), VoronoiCell{});
    if (out.sites.empty()) return out;

    const std::vector<int> keep = distinctSites(out.sites);
    const double spacing = std::sqrt(period.x * period.y / static_cast<double>(keep.size()));
    const double maxPeriod = std::max(period.x, period.y);
    double band = std::min(4.0 * spacing, maxPeriod);
    for (;;) {
        const bool last = band >= 2.0 * maxPeriod;
        const glm::dvec2 coverLo = lo - glm::dvec2(band);
        const glm::dvec2 coverHi = hi + glm::dvec2(band);
        const int kx = static_cast<int>(std::ceil(band / period.x));
        const int ky = static_cast<int>(std::ceil(band / period.y));
        std::vector<ExtPoint> ext;
        for (int s : keep) ext.push_back({out.sites[static_cast<std::size_t>(s)], s, s, 0, 0});
        const int canonical = static_cast<int>(ext.size());
        for (int oy = -ky; oy <= ky; ++oy)
            for (int ox = -kx; ox <= kx; ++ox) {
                if (ox == 0 && oy == 0) continue;
                for (int i = 0; i < canonical; ++i) {
                    const ExtPoint& c = ext[static_cast<std::size_t>(i)];
                    const glm::dvec2 p = c.p + glm::dvec2(ox * period.x, oy * period.y);
                    if (p.x < coverLo.x || p.y < coverLo.y || p.x > coverHi.x || p.y > coverHi.y)
                        continue;
                    ext.push_back({p, c.id, c.site, ox, oy});
                }
            }
        Builder builder(out, std::move(ext), canonical, coverLo, coverHi, !last);
        if (builder.run()) break;
        band *= 2.0;
    }
    return out;
}

}  // namespace celwater
