#pragma once
/// \file
/// Surface appearance for the generated worlds: one grey 8-bit texture image per
/// surface, drawn from classes that span what real surfaces show (docs/worlds.md):
/// procedural noise with a random spectrum (fine broadband, coarse, anisotropic
/// stripes, low contrast) or a crop of a photograph shipped in data/, with a
/// random tile size, contrast and mean brightness (albedo times a per-surface
/// light level). Everything is computed from GenRng draws with integer and
/// IEEE arithmetic only, except the photographs' decoding (libpng/libjpeg).

#include <string>
#include <vector>

#include "render/mesh.h"
#include "worlds/gen_rng.h"

namespace wallflow::worlds {

enum class TextureClass { kFine, kCoarse, kStripes, kLowContrast, kPhoto };

/// "fine", "coarse", "stripes", "low_contrast", "photo".
const char* TextureClassName(TextureClass c);

/// The photographs a kPhoto surface crops, relative to the data directory.
const std::vector<std::string>& PhotoFiles();

/// The data directory: $WALLFLOW_DATA_DIR if set, else the source tree's data/.
std::string DataDir();

/// A surface's texture: the material (image texture, name ending in the class
/// name) and how its uvs (metres on the surface) map onto the image.
struct GenSurface {
  render::Material material;
  TextureClass cls = TextureClass::kFine;
  double tile_m = 1.0;  ///< Metres per repeat of the image.
  /// Rotation of the pattern on the surface, as a unit vector (cos, sin) drawn
  /// by normalising a uniform draw (no libm trigonometry).
  double cos_a = 1.0, sin_a = 0.0;
};

/// Draws a class (probabilities in docs/worlds.md) and its parameters, and makes
/// the image. Throws std::runtime_error naming a photograph that cannot be read.
GenSurface DrawSurface(const std::string& name, GenRng& rng);

/// The same for a given class.
GenSurface MakeSurface(const std::string& name, TextureClass cls, GenRng& rng);

/// Maps the mesh's uvs (metres) onto the surface's image: rotated by (cos_a, sin_a),
/// divided by tile_m.
void MapUvs(render::Mesh& mesh, const GenSurface& surface);

}  // namespace wallflow::worlds
