// Colormaps for heatmaps and depth: viridis, magma, turbo (sequential) and Moreland's cool-warm
// (diverging), as 256-entry RGB tables with linear interpolation.
#pragma once
#include <array>
#include <cstdint>
#include <string>

namespace td::render {

enum class Colormap { kViridis, kMagma, kTurbo, kCoolWarm };

using Rgb8 = std::array<uint8_t, 3>;

// "viridis" | "magma" | "turbo" | "coolwarm"; throws td::engine::UsageError naming the bad value.
Colormap parseColormap(const std::string& name);
const char* colormapName(Colormap map);

// The colour at t in [0, 1] (clamped), interpolated between table entries. NaN gives mid grey.
Rgb8 colormapRgb(Colormap map, double t);

// The 256-entry table (entry i is t = i / 255). Built once per map, thread-safe.
const std::array<Rgb8, 256>& colormapTable(Colormap map);

}  // namespace td::render
