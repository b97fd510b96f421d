// celwater — Voronoi diagrams of point sites in a rectangle: bounded (cells clipped to the box)
// and tileable (periodic: the diagram of the sites repeated on a lattice with the box as its
// period).
//
// Source: paper section 3, eq. (1): VP(p_i) = {q : |p_i - q| <= |p_j - q|}; the diagram is the dual
// of the Delaunay triangulation (built with CGAL's Delaunay_triangulation_2, Epick kernel).
// Periodic diagrams use ghost copies of the sites in a band around the box instead of CGAL's
// periodic triangulation (about ten times faster, same edges); the band grows until every
// Delaunay face of a cell has its empty circumcircle inside the covered area, so the result is
// exact whatever the distribution. Bounded diagrams add the mirror images of the sites across
// the four sides: the bisectors with the mirrors are the box sides, so cells come out clipped.
//
// Units are the caller's (texture pixels in the caustics effect); x right, y down or up as the
// caller likes (orientation below assumes y up: cells are counter-clockwise; with y down they
// are clockwise on screen). No CGAL type appears here: the diagram is plain data.
//
// Degenerate input: no sites gives an empty diagram. Duplicate sites keep the first; the later
// copies get empty cells. Sites outside the box are clamped into it (bounded) or wrapped into it
// (periodic). Four or more cocircular sites give coincident vertices joined by zero-length edges.
#ifndef CELWATER_CORE_VORONOI_VORONOI_H
#define CELWATER_CORE_VORONOI_VORONOI_H

#include "core/math/random.h"

#include <glm/vec2.hpp>

#include <cstdint>
#include <vector>

namespace celwater {

/// One Voronoi edge: from `vertices[v0] + shift0` to `vertices[v1] + shift1`. The shifts are 0 in
/// a bounded diagram; in a periodic one they are whole multiples of the period that place both
/// ends next to the canonical copy of `site0` (the edge may then stick out of the box: draw it
/// with wrap-around). `site0` is on the left of v0→v1 (y up), `site1` on the right, or -1 for an
/// edge on the box boundary of a bounded diagram.
struct VoronoiEdge {
    int v0 = -1;
    int v1 = -1;
    glm::dvec2 shift0{0.0};
    glm::dvec2 shift1{0.0};
    int site0 = -1;
    int site1 = -1;
};

/// The cell of one site: a convex polygon, counter-clockwise (y up). Corner k is
/// `vertices[corners[k]] + shifts[k]` (in the frame of the site's canonical copy); side k joins
/// corner k to corner k+1 (cyclic) and is edge `edges[k]`, traversed v1→v0 when `reversed[k]`.
/// Empty for a duplicate site.
struct VoronoiCell {
    std::vector<int> corners;
    std::vector<glm::dvec2> shifts;
    std::vector<int> edges;
    std::vector<bool> reversed;
};

struct VoronoiDiagram {
    glm::dvec2 lo{0.0};        ///< box corner (minimum)
    glm::dvec2 hi{0.0};        ///< box corner (maximum); the period of a periodic diagram is hi-lo
    bool periodic = false;
    std::vector<glm::dvec2> sites;     ///< as given (clamped / wrapped into the box)
    std::vector<glm::dvec2> vertices;  ///< Voronoi vertices; periodic: each in [lo, hi) once
    std::vector<VoronoiEdge> edges;    ///< each edge once
    std::vector<VoronoiCell> cells;    ///< one per site, same order

    /// Position of corner k of cell c, in that cell's frame.
    glm::dvec2 corner(int c, int k) const {
        const VoronoiCell& cell = cells[static_cast<std::size_t>(c)];
        return vertices[static_cast<std::size_t>(cell.corners[k])] + cell.shifts[k];
    }
};

/// Voronoi diagram of `sites` clipped to the box [lo, hi] (hi > lo). Boundary edges (site1 = -1)
/// run along the box sides; vertices include the points where cells meet the sides and the box
/// corners.
VoronoiDiagram buildVoronoi(const std::vector<glm::dvec2>& sites, glm::dvec2 lo, glm::dvec2 hi);

/// Voronoi diagram of `sites` repeated with period (hi - lo) in x and y: a tileable diagram. Every
/// cell is bounded and no edge lies on the box sides; a cell crossing a side is one cell (one
/// site index) on both sides.
VoronoiDiagram buildPeriodicVoronoi(const std::vector<glm::dvec2>& sites, glm::dvec2 lo,
                                    glm::dvec2 hi);

/// `count` sites uniformly distributed in [lo, hi) (paper 4.1: "sites with uniform
/// distribution"), site i a pure function of (seed, i). count <= 0 gives none.
inline std::vector<glm::dvec2> uniformSites(std::uint64_t seed, int count, glm::dvec2 lo,
                                            glm::dvec2 hi) {
    std::vector<glm::dvec2> out;
    if (count <= 0) return out;
    out.reserve(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i) {
        CounterRng rng(hashKeys(seed, {0x5173, i}));
        double x = rng.uniform();
        double y = rng.uniform();
        out.emplace_back(lo.x + x * (hi.x - lo.x), lo.y + y * (hi.y - lo.y));
    }
    return out;
}

}  // namespace celwater

#endif  // CELWATER_CORE_VORONOI_VORONOI_H
