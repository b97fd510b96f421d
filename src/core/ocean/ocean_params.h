// celwater — the ocean's wave parameters as every effect on the FFT ocean takes them (ocean,
// wake, longshore): the keys of schemas/shared/ocean_waves.json, validated and with their
// defaults filled in by the host, read into OceanSettings. One reader, so the three effects
// take the same waves from the same parameters.
#ifndef CELWATER_CORE_OCEAN_OCEAN_PARAMS_H
#define CELWATER_CORE_OCEAN_OCEAN_PARAMS_H

#include "core/ocean/ocean.h"

#include <celwater/params.h>

#include <cstdint>

namespace celwater {
namespace ocean {

/// The waves of `p` (an object holding the ocean_waves keys: grid, patch_size, wind_speed, ...,
/// foam_gain, simd_fft) and the job's seed. Throws ParamError naming the key on a bad value.
OceanSettings readWaveSettings(const Params& p, std::uint64_t seed);

}  // namespace ocean
}  // namespace celwater

#endif  // CELWATER_CORE_OCEAN_OCEAN_PARAMS_H
