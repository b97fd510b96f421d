// The ocean's wave parameters, read once (see ocean_params.h). Ranges and defaults are the
// schema's (schemas/shared/ocean_waves.json): the host validated them before any effect exists.
#include "core/ocean/ocean_params.h"

#include <string>

namespace celwater {
namespace ocean {

OceanSettings readWaveSettings(const Params& p, std::uint64_t seed) {
    OceanSettings s;
    s.grid = p.get<int>("grid");
    if (s.grid < 8 || s.grid > 4096 || (s.grid & (s.grid - 1)) != 0)
        throw ParamError(p.path() + ".grid: expected a power of two, found " +
                         std::to_string(s.grid));
    s.patchSize = p.get<double>("patch_size");
    s.windSpeed = p.get<double>("wind_speed");
    s.windDirection = p.get<double>("wind_direction");
    const std::string spectrum = p.get<std::string>("spectrum");
    if (spectrum == "phillips") s.spectrum = SpectrumType::Phillips;
    else if (spectrum == "jonswap") s.spectrum = SpectrumType::Jonswap;
    else
        throw ParamError(p.path() + ".spectrum: expected one of \"phillips\", \"jonswap\", "
                         "found \"" + spectrum + "\"");
    s.jonswapGamma = p.get<double>("jonswap_gamma");
    s.fetch = p.get<double>("fetch");
    s.smallWaveCutoff = p.get<double>("small_wave_cutoff");
    s.choppiness = p.get<double>("choppiness");
    s.depth = p.get<double>("depth");
    s.amplitude = p.get<double>("amplitude");
    s.loopPeriod = p.get<double>("loop_period");
    s.foamThreshold = p.get<double>("foam_threshold");
    s.foamGain = p.get<double>("foam_gain");
    s.simdFft = p.get<bool>("simd_fft");
    s.seed = seed;
    return s;
}

}  // namespace ocean
}  // namespace celwater
