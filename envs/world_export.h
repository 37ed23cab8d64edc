// Export of a world batch: the signed ESDF as a float32 .npy of shape (N, NZ, NY, NX) and the
// per-env metadata as JSON beside it, both written under temporary names and renamed together.
#pragma once

#include <string>

#include "envs/world_batch.h"

namespace aerobatch {

// FILE.npy -> FILE.json (the extension replaced, or appended when there is none).
std::string metadata_path_for(const std::string& npy_path);

// The metadata document: the tensor's shape and conventions, then one object per env with
// index, family, seed, resolution, origin, dims, start, goal, free voxels and volume, parameters.
std::string world_metadata_json(const WorldBatch& batch);

// Writes npy_path and its metadata file; nothing is left behind on failure.
void export_worlds(const WorldBatch& batch, const std::string& npy_path);

}  // namespace aerobatch
