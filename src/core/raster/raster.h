// celwater — an anti-aliased rasteriser into float coverage images: variable-width strokes along
// polylines and filled polygons. It draws the curvy lines of the caustic network with their
// sinusoidal width (paper 4.1, Fig. 4b), the round-corner fills (Fig. 4c), the light-scattering
// beams (4.2, Fig. 5) and the holes of wake and longshore foam (5.1, Fig. 7).
//
// Coordinates are pixels: pixel (x, y) covers [x, x+1) × [y, y+1), its centre at (x+0.5, y+0.5),
// row 0 first (as celwater::Image). Coverage is in [0, 1] times the shape's `value`.
// - Strokes: each polyline segment is a capsule whose radius goes linearly from w_i/2 to
//   w_{i+1}/2 (w = full width per sample, pixels); coverage is the exact 1-D box-filter overlap of
//   the pixel with the stroke across its nearest centre-line point (analytic: right for hairlines
//   thinner than a pixel as for wide lines), computed in single precision relative to the
//   segment (about 1e-6 accurate; exactly 1 inside), four pixels at a time with SSE2 and the
//   same bytes on the scalar path.
// - Polygons: one or more rings (holes are rings of either orientation under even-odd, of the
//   opposite orientation under non-zero), `samples` sub-scanlines per pixel row, each with exact
//   horizontal span coverage (analytic in x, supersampled in y), scanned down a band with an
//   active edge list. Labels sample one scanline through the pixel centres; an edge holds
//   y0 <= y < y1 and a span x0 <= x < x1, so a centre on a border between two cells of a
//   partition belongs to the cell below / to the right.
// - Shapes combine by maximum, so the result is independent of the order of adding and of the
//   thread count (rows are split into bands rendered in parallel with TBB, each pixel written by
//   one task only): the same shapes give the same bytes.
// - Wrap-around (tileable textures): a shape crossing a side also draws on the opposite side.
// Empty input: an all-zero image (renderLabels: all `background`). Strokes with fewer than two
// points, or non-positive widths, draw nothing; polygon rings with fewer than three points too.
#ifndef CELWATER_CORE_RASTER_RASTER_H
#define CELWATER_CORE_RASTER_RASTER_H

#include <glm/vec2.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace celwater {

/// One float per pixel, row-major, row 0 first.
struct CoverageImage {
    int width = 0;
    int height = 0;
    std::vector<float> values;

    CoverageImage() = default;
    CoverageImage(int w, int h, float fill = 0.0f)
        : width(w), height(h),
          values(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {}
    float& at(int x, int y) { return values[static_cast<std::size_t>(y) * width + x]; }
    float at(int x, int y) const { return values[static_cast<std::size_t>(y) * width + x]; }
};

enum class FillRule { NonZero, EvenOdd };

struct RasterOptions {
    bool wrapX = false;    ///< shapes wrap around the left/right sides (tileable in x)
    bool wrapY = false;    ///< shapes wrap around the top/bottom sides (tileable in y)
    int samples = 4;       ///< sub-scanlines per pixel row for polygons (>= 1)
    int bandHeight = 32;   ///< rows per parallel task
};

class Rasterizer {
public:
    Rasterizer(int width, int height, RasterOptions options = {});

    /// A stroke through `points` (pixels) with full width `widths[i]` (pixels) at point i
    /// (widths.size() == points.size(), else std::invalid_argument). Round caps and joins.
    void addStroke(const std::vector<glm::dvec2>& points, const std::vector<double>& widths,
                   float value = 1.0f);
    /// A stroke of constant width.
    void addStroke(const std::vector<glm::dvec2>& points, double width, float value = 1.0f);
    /// A filled polygon made of `rings` (each implicitly closed).
    void addPolygon(const std::vector<std::vector<glm::dvec2>>& rings,
                    FillRule rule = FillRule::NonZero, float value = 1.0f);
    void addPolygon(const std::vector<glm::dvec2>& ring, FillRule rule = FillRule::NonZero,
                    float value = 1.0f) {
        addPolygon(std::vector<std::vector<glm::dvec2>>{ring}, rule, value);
    }

    /// Drops every shape.
    void clear();
    std::size_t shapeCount() const { return mShapes.size(); }
    int width() const { return mWidth; }
    int height() const { return mHeight; }

    /// Anti-aliased coverage of all shapes (max-combined) into `out` (resized, overwritten).
    void render(CoverageImage& out) const;
    /// Combines the coverage into `target` (same size) by maximum.
    void renderMax(CoverageImage& target) const;
    /// Point-sampled labels: each pixel gets the largest `value` of the polygons containing its
    /// centre, or `background`. Strokes are ignored. For cell-id maps of a partition.
    void renderLabels(CoverageImage& out, float background) const;

    /// Band-by-band drawing, for callers that consume the image in row bands without a
    /// full-size buffer (same bytes as render / renderLabels). Band b holds rows
    /// [b · bandHeight, min(height, (b + 1) · bandHeight)).
    using BandBins = std::vector<std::vector<std::size_t>>;
    int bandCount() const;
    /// The shapes touching each band (labels: polygons only); build once, then read-only.
    BandBins binBands(bool labels) const;
    /// Draws band `band` into `rows` (that band's rows, row-major, width() wide), combining by
    /// maximum with what is there (coverage) or point-sampled (labels). Thread-safe.
    void renderBand(const BandBins& bins, int band, float* rows, bool labels) const;

private:
    struct Segment {
        glm::dvec2 a;
        glm::dvec2 b;
        double ra;
        double rb;
        double ylo, yhi;  ///< y extent with the radius and a pixel of slack (band culling)
    };
    struct Edge {
        double x0, y0, x1, y1;  ///< y0 < y1
        int dir;                ///< +1 if the ring went down (increasing y), else -1
    };
    struct Shape {
        bool polygon = false;
        FillRule rule = FillRule::NonZero;
        float value = 1.0f;
        glm::dvec2 lo{0.0};
        glm::dvec2 hi{0.0};
        std::size_t first = 0;  ///< into mSegments or mEdges
        std::size_t count = 0;
        // Polygons (edges sorted by y0): mEdgeRows[rowFirst + r] is the first edge reaching
        // below edgeTop + r, for r < rowCount (beyond: none).
        double edgeTop = 0.0;
        std::size_t rowFirst = 0;
        std::size_t rowCount = 0;
    };
    struct Instance {
        std::size_t shape;
        glm::dvec2 offset;
        int y0;  ///< pixel rows touched, clipped to the image
        int y1;  ///< exclusive
    };

    void addShape(Shape shape);
    void draw(CoverageImage& target, bool labels) const;
    /// A polygon edge crossed by the current scanline, at x.
    struct Crossing {
        double x;
        const Edge* edge;
    };
    struct Scratch {
        std::vector<float> acc;          ///< coverage of the current row (polygons)
        std::vector<Crossing> active;    ///< polygon edges crossing the current scanline
    };
    /// `rows` holds image rows from `rowBase` on.
    void drawStroke(float* rows, int rowBase, const Instance& in, int row0, int row1) const;
    /// The first edge of `shape` that may reach rows from row0 on, or null if none does.
    const Edge* firstEdge(const Shape& shape, const Instance& in, int row0) const;
    /// Coverage, or (labels) point-sampled values.
    template <bool labels>
    void drawPolygon(float* rows, int rowBase, const Instance& in, int row0, int row1,
                     Scratch& scratch) const;
    /// Combines a polygon's row coverage a[from, to) into `row` by maximum and clears it.
    void flushRow(float* row, float* a, int from, int to, float value) const;

    int mWidth;
    int mHeight;
    RasterOptions mOptions;
    std::vector<Shape> mShapes;
    std::vector<Segment> mSegments;
    std::vector<Edge> mEdges;
    std::vector<std::uint32_t> mEdgeRows;
    std::vector<Instance> mInstances;
};

}  // namespace celwater

#endif  // CELWATER_CORE_RASTER_RASTER_H
