// Per-vertex attributes from per-corner UVs: glTF (like every GPU format)
// keeps one texture coordinate per vertex, so a vertex whose corners carry
// different UVs (a seam) becomes one vertex per distinct UV.
#ifndef FACETUNE_CORE_MESH_UV_SEAMS_H_
#define FACETUNE_CORE_MESH_UV_SEAMS_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

// [3F, 2] float32, row-major: texture coordinates per triangle corner, row
// 3f + c for corner c of triangle f (OBJ's convention: v up). Per corner,
// as OBJ stores them: a vertex on a UV seam has one per side.
using CornerUvs = Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor>;

// A mesh's vertices split at its UV seams.
struct UvSplit {
  // [V'] int32: the original vertex of each split vertex. Split vertex i is
  // vertex i for i < V (its first corner's UV), so a mesh without seams
  // keeps its order; the copies a seam needs follow, in order of first use.
  std::vector<int32_t> source;
  Triangles triangles;  // [F, 3] int32 into the split vertices
  // [V', 2] float32, each split vertex's UV (OBJ's convention, v up); (0, 0)
  // for a vertex in no triangle.
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> uvs;

  // Rows of `values` ([V, k], per original vertex) per split vertex.
  template <typename Matrix>
  Matrix Gather(const Matrix& values) const {
    Matrix out(static_cast<int64_t>(source.size()), values.cols());
    for (size_t i = 0; i < source.size(); ++i) {
      out.row(static_cast<int64_t>(i)) = values.row(source[i]);
    }
    return out;
  }
};

// OK for `uvs` of one finite UV per corner of `faces` triangles ([3F, 2]),
// or empty; InvalidArgument naming the counts otherwise.
absl::Status CheckCornerUvs(int64_t faces, const CornerUvs& uvs);

// Corners with bitwise-equal UVs share a vertex. InvalidArgument when
// `uvs` is not [3F, 2] for the F triangles, for a non-finite UV, or for a
// triangle index outside [0, vertices).
absl::StatusOr<UvSplit> SplitAtUvSeams(const Triangles& triangles,
                                       int64_t vertices, const CornerUvs& uvs);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_UV_SEAMS_H_
