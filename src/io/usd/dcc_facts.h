// celwater — NAME.dcc.json, the facts the USD export writes beside the stage for DCC helpers
// (dcc/blender/celwater_blender.py): what a DCC's own USD importer does not hand its scripts
// (Blender's Python has no `pxr`), so that a helper reads them with a JSON parser instead of
// the stage, and the preview's cel shading of each material, which UsdPreviewSurface cannot
// say. Written by UsdStageWriter::finish() with the stage (from the records in a farm job's
// last step), atomically, recorded in the manifest.
//
// Format "celwater-dcc", version kDccFactsVersion. Paths of files are relative to the stage's
// folder; prim and property paths are the stage's; colours are the working space's, linear.
//
//   format, version            "celwater-dcc", 1
//   stage                      the root layer's file name, "NAME.usda"
//   frames, fps                the stage's frames (every time sample is at one of them)
//   working_space              the colour space the stage's colours are tagged with ("" = none)
//   to_linear_rec709           3 rows of 3: rec709 = M · working (null: the config has no
//                              linear Rec.709)
//   colours                    {"<prim>.<attribute>": [r, g, b(, a)]}: every value the stage
//                              tags with the working space (a texture's scale or bias too), at
//                              its default time
//   textures                   {"<shader or dome prim>": {layer, file (the first frame's),
//                              colour (tagged: a colour texture), wrap ("repeat" | "black")}}:
//                              every file-per-frame texture; the file of frame f is the
//                              layer's `textures/<layer>.<f>.exr`
//   placements                 {"<UsdTransform2d prim>": {texture (its shader), scale,
//                              rotation (degrees), translation, samples: [[frame, sx, sy,
//                              rotation, tx, ty], ...] (empty: the value holds every frame)}}
//   cel                        {"<material prim>": {model, and the CelShading's fields
//                              (celToJson), with masks and layers as their shader prims; color,
//                              opacity (the look's); see_through (its shader, or null); sun
//                              (the light prim, or null), sun_towards ([x, y, z], stage space),
//                              sun_tint (colour × intensity)}}
#ifndef CELWATER_IO_USD_DCC_FACTS_H
#define CELWATER_IO_USD_DCC_FACTS_H

#include <celwater/framedata.h>

#include <nlohmann/json.hpp>

namespace celwater::io {

constexpr int kDccFactsVersion = 1;

/// A CelShading as JSON (layer names as they are) and back, floats exact through doubles: the
/// first frame's record carries the looks this way.
nlohmann::json celToJson(const CelShading& cel);
CelShading celFromJson(const nlohmann::json& j);

}  // namespace celwater::io

#endif  // CELWATER_IO_USD_DCC_FACTS_H
