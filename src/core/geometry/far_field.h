// celwater — the far field of a grid: lines beyond its edges, farther and farther apart, out to
// the horizon a shot's camera sees, so that the water (and a beach's ground) reach it and no shot
// sees the end of the world. Pure geometry; the effects decide what the far field holds (calm
// water, flat ground).
#ifndef CELWATER_CORE_GEOMETRY_FAR_FIELD_H
#define CELWATER_CORE_GEOMETRY_FAR_FIELD_H

#include <vector>

namespace celwater {

/// How far the far field reaches beyond a grid's edges, metres: inside the cameras' far plane
/// (Camera::clippingRange, 10 km), so that it is drawn; its edge lies h / kHorizonReach radians
/// below the horizon for a camera h metres above the water (7 m: 0.04°, under a pixel of a
/// 1280-pixel 74° shot), in the haze.
constexpr double kHorizonReach = 9000.0;

/// The gaps between a far field's lines grow by this factor, from the grid's own spacing: the
/// first lines are as fine as the grid, where the water's waves fade out; about 19 lines reach
/// 9 km from a 0.25 m grid.
constexpr double kFarFieldGrowth = 1.6;

/// A grid's water calms over its outer metres, where its own lines sample the waves (the far
/// field's lines soon lie too far apart for that: waves sampled there alias into streaks):
/// calm, flat water beyond, and no line where the waves stop.
constexpr double kFarFieldFade = 40.0;

/// Distances beyond an edge, metres, ascending: `step`, then each gap kFarFieldGrowth times the
/// last, the last one `reach` exactly. Empty for reach <= 0; step must be > 0.
std::vector<double> farFieldOffsets(double step, double reach = kHorizonReach);

/// One axis of a uniform grid of `count` lines from `first` to `last` (count >= 2), with the far
/// field's lines before and after it: first − offsets (farthest first), the grid's own lines
/// (first + (last − first) · i / (count − 1)), then the last of them + offsets.
/// The grid's first line is at index farFieldOffsets(step, reach).size().
std::vector<double> farFieldAxis(double first, double last, int count, double reach = kHorizonReach);

/// Where `value` lies on the ascending `axis`, as a fractional index (clamped to its ends).
double axisIndex(const std::vector<double>& axis, double value);

/// The coordinate at a fractional index of `axis` (linear between its lines, clamped).
double axisAt(const std::vector<double>& axis, double index);

}  // namespace celwater

#endif  // CELWATER_CORE_GEOMETRY_FAR_FIELD_H
