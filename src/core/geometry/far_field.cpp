// The far field's lines (see far_field.h).
#include "core/geometry/far_field.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace celwater {

std::vector<double> farFieldOffsets(double step, double reach) {
    if (!(step > 0.0)) throw std::invalid_argument("farFieldOffsets: step must be > 0");
    std::vector<double> out;
    double gap = step, at = step;
    while (at < reach) {
        out.push_back(at);
        gap *= kFarFieldGrowth;
        at += gap;
    }
    // The last gap grows into the reach rather than leaving a sliver before it.
    if (!out.empty() && reach - out.back() < gap / kFarFieldGrowth) out.back() = reach;
    else if (reach > 0.0) out.push_back(reach);
    return out;
}

std::vector<double> farFieldAxis(double first, double last, int count, double reach) {
    if (count < 2 || !(last > first)) throw std::invalid_argument("farFieldAxis: needs count >= 2 and last > first");
    const std::vector<double> off = farFieldOffsets((last - first) / (count - 1), reach);
    std::vector<double> axis;
    axis.reserve(off.size() * 2 + static_cast<std::size_t>(count));
    for (auto it = off.rbegin(); it != off.rend(); ++it) axis.push_back(first - *it);
    // The grid's lines as buildRegionMesh spaces them (so its vertices keep their places).
    for (int i = 0; i < count; ++i) axis.push_back(first + (last - first) * i / (count - 1));
    const double end = axis.back();
    for (double d : off) axis.push_back(end + d);
    return axis;
}

double axisIndex(const std::vector<double>& axis, double value) {
    if (axis.size() < 2 || value <= axis.front()) return 0.0;
    if (value >= axis.back()) return double(axis.size() - 1);
    const std::size_t i = std::size_t(std::upper_bound(axis.begin(), axis.end(), value) - axis.begin()) - 1;
    return double(i) + (value - axis[i]) / (axis[i + 1] - axis[i]);
}

double axisAt(const std::vector<double>& axis, double index) {
    if (axis.empty()) return 0.0;
    if (index <= 0.0) return axis.front();
    const double last = double(axis.size() - 1);
    if (index >= last) return axis.back();
    const std::size_t i = std::size_t(index);
    return axis[i] + (axis[i + 1] - axis[i]) * (index - double(i));
}

}  // namespace celwater
